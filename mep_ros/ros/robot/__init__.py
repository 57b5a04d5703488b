"""A real robot as a world: :mod:`.resolve` (a robot file checked against the installed interfaces,
no rclpy), :mod:`.link` (``RobotLink``: feature subscriptions, guarded calls and readback on the
bridge node), :mod:`.interfaces` (interface classes imported by type name)."""
