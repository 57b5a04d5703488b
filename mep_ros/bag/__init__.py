"""The bags the recorder writes (rosbag2 directories of MCAP files) and the offline tools on them.

Nothing here imports rclpy when imported (``mep bag replay`` loads it when it runs). Files:

- :mod:`.writer`: :class:`~.writer.BagWriter`, the crash-safe MCAP writer the recorder uses;
- :mod:`.reader`: :class:`~.reader.Bag`, reading a bag back with rosbags (raw and decoded messages);
- :mod:`.recover`: salvaging the messages of a bag whose writer crashed (``mep bag recover``);
- :mod:`.types`: the mep topics of a bag, the ``ros2msg`` schema texts of installed types, and the
  rosbags typestore that reads them;
- :mod:`.cli`: ``mep bag info|learn|report|replay|recover`` (registered by :mod:`mep_ros.cli.bag`).
"""
