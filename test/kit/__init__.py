"""The tests' shared tooling, one home per concern: ``nodes`` (node processes and the calls to
them), ``ros`` (in-process nodes), ``robot`` (the demo robot and the bridge as processes), ``dask``
(a Dask cluster).

The fixtures over them (``procs``, ``ros``, ``cell``, ``running``, ``dask_cluster``) and
``wait_until`` / ``domain_id`` are in test/conftest.py.
"""
