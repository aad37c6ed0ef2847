"""Fleet re-identification: many axes over months, a results store, wear alarms.

The daily test of an axis (:mod:`~feeddrive.fleet.daily`) and the wear laws that
change it (:mod:`~feeddrive.fleet.wear`); the fleet generator
(:mod:`~feeddrive.fleet.generate`); the results store (:mod:`~feeddrive.fleet.store`,
SQLAlchemy); the parallel identification of every record on dask.distributed
(:mod:`~feeddrive.fleet.runner`); per-axis trends, drift detection and alarms
(:mod:`~feeddrive.fleet.trends`) and their report page (:mod:`~feeddrive.fleet.page`).
See ``docs/fleet.md``.
"""
