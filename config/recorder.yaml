# recorder parameters.
/**:
  ros__parameters:
    bag_path: ""            # "" = bags/mep_<timestamp>; the orchestrator sets runs/<ts>/bag
    prefix: ""              # "" = the node's namespace
    extra_topics: ""        # more topics (a robot's own), comma- or space-separated; any installed type
    topic_regex: ""         # also every topic whose full name matches this regex ("" = none)
    chunk_size: 32768       # bytes; a crash loses at most one chunk (and at most flush_period s)
    max_file_mb: 64.0
    max_file_seconds: 300.0
    max_total_mb: 4096.0    # the bag stops growing before its files pass this (0 = no cap); later messages: dropped
    max_files: 0            # the bag stops after this many files (0 = no limit)
    max_message_kb: 1024.0  # a longer message is refused and counted (0 = no limit)
    flush_period: 0.25
    discovery_period: 0.5
    service_events: true    # <service>/_service_event
    action_topics: true     # <action>/_action/feedback and _action/status
