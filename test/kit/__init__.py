"""The tests' shared tooling, one home per concern; the fixtures over it are in test/conftest.py.

``paths`` (REPO and its folders, ``load_file``), ``worlds`` (the chain and tiny worlds),
``strategies`` (hypothesis strategies over Mining), ``calls`` (list, act, execute, wait for the
skill server), ``procs`` (child processes by PID, the mep nodes of a test, the mep argv, ROS
environments), ``ros`` (in-process nodes), ``skill_system`` (world_sim + skill_server in process
on a trained library), ``robot`` (the demo robot and the bridge), ``bags`` and ``bag_peer`` (typed
sessions, offline bags, the recorder tests' peer node), ``dask`` (a Dask cluster).
"""
