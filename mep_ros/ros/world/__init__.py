"""A world over ROS: :mod:`.port` (the learner's port to any world server), :mod:`.topics` (what a
world server publishes and keeps), :mod:`.intake` (steps others caused, learned as the world
recorded them), :mod:`.admission` (the rules the intake and offline learning share),
:mod:`.messages` (world messages to and from core objects, validated)."""
