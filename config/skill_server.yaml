# skill_server parameters (learner settings are MepConfig fields; see docs/learner.md).
/**:
  ros__parameters:
    variant: mep_plus             # learner defaults: mep_plus (ours) or mep (the paper's reading)
    seed: 0
    train_steps: 5000
    library_path: ""              # "" = no persistence; the orchestrator sets runs/<ts>/library.json
    autosave_period: 30.0         # s; 0 = off
    autosave_observations: 1000   # new transitions; 0 = off
    execute_budget: 0             # 0 = the world's episode length
    act_timeout: 5.0
    world_timeout: 0.0            # 0 = keep waiting for world_sim
    events: all
    train_events: arm_created,arm_refined,arm_retired
    introspection: true
