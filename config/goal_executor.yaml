# goal_executor parameters.
/**:
  ros__parameters:
    goal: ""            # "" = the world's test goal; e.g. "necklace=1" or "a=1,b=1"
    max_steps: 0        # 0 = the world's episode length
    max_attempts: 50
    skill_timeout: 60.0
    busy_timeout: 10.0  # most seconds a run waits in all for a busy skill server, then it ends BUSY
    introspection: true
