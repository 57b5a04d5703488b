# world_sim parameters. '/**' matches the node under any namespace (the orchestrator uses /mep).
/**:
  ros__parameters:
    world: mining          # built-in name or path to a world file
    noise_model: ""        # "" = the world file's; single_flip | independent_flip | none
    noise: -1.0            # -1 = the world file's probability
    seed: 0
    episode_length: 0      # 0 = the world file's
    introspection: true    # <service>/_service_event topics for the recorder
