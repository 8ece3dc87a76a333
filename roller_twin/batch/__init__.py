"""The batch layer: many closed-loop runs (``roller-twin study``) and many bags
(``roller-twin replay-many``) as independent Dask tasks (no rclpy import).

- :mod:`.cluster`: a Dask client (an embedded LocalCluster, or an existing cluster by address)
  and running a list of tasks with a progress line;
- :mod:`.output`: the one place that writes an output directory (staged, then moved in place);
- :mod:`.tables`: Parquet + CSV tables with fixed columns;
- :mod:`.study`, :mod:`.summary`: the study (spec, runs, metrics, summary.md / summary.png);
- :mod:`.replay_many`: the fleet replay.
"""
