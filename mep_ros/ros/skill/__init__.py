"""The skill server's behaviour and its ROS face: :mod:`.service` (``SkillService``: execute,
propose, train, save and load, without ROS), :mod:`.params` (its node parameters), :mod:`.messages`
(its messages of core values), :mod:`.autosave` (when to save), :mod:`.feedback` (step feedback at a
bounded rate)."""
