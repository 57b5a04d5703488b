"""One long request at a time: :mod:`.slot` (``RequestSlot``: who runs, the busy refusal, the cancel
flag; no ROS) and :mod:`.runner` (``RequestRunner``: a node's requests on its worker thread, errors
as reply codes; ``BusyWait`` for a caller of a busy peer)."""
