# recorder parameters.
/**:
  ros__parameters:
    bag_path: ""            # "" = bags/mep_<timestamp>; the orchestrator sets runs/<ts>/bag
    prefix: ""              # "" = the node's namespace
    chunk_size: 32768       # bytes; a crash loses at most one chunk (and at most flush_period s)
    max_file_mb: 64.0
    max_file_seconds: 300.0
    flush_period: 0.25
    discovery_period: 0.5
    service_events: true
