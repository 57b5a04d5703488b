"""How a mep node process runs: :mod:`.runtime` (the main loop, worker thread, rate-limited logs),
:mod:`.signals` (SIGINT/SIGTERM before rclpy), :mod:`.domain` (the ``ROS_DOMAIN_ID`` rule),
:mod:`.params` (node parameters declared once), :mod:`.paths` (paths confined to allowed
directories)."""
