"""The bags the recorder writes (rosbag2 directories of MCAP files) and the offline tools on them.

Nothing here imports rclpy when imported (``mep bag replay`` loads it when it runs). Files:

- :mod:`.writer`: :class:`~.writer.BagWriter`, the crash-safe MCAP writer the recorder uses;
- :mod:`.types`: the mep topics and their types, the ``ros2msg`` schema texts of installed types,
  their classes and hashes;
- :mod:`.typestore`: the rosbags typestore that reads those schemas back;
- :mod:`.reader`: :class:`~.reader.Bag`, a bag read with rosbags (raw and decoded messages);
- :mod:`.summary`: ``mep bag info`` and ``mep bag report`` as data;
- :mod:`.learn`: a bag's world and transitions, and the library ``mep bag learn`` rebuilds;
- :mod:`.replay`: ``mep bag replay``, the recorded topics published again;
- :mod:`.recover`: ``mep bag recover``, the messages of a bag whose writer crashed;
- :mod:`.cli`: the ``mep bag`` command line and what each tool prints (registered by
  :mod:`mep_ros.cli.bag`).
"""
