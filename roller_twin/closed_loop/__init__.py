"""The closed loop of the twin — simulator, estimator, controller — in one place, without ROS.

- :mod:`.scenario` — the simulator's parameters (:data:`~.scenario.SIMULATOR_PARAMS`), scenarios
  (``config/scenarios``), :func:`~.scenario.build_simulator` and the chunking of its output into
  messages;
- :mod:`.node_params` — the estimator's and controller's node parameter sets and what of them
  their cores take;
- :mod:`.config` — a run's parameters: the node sections of a twin parameter file, a run
  assembled as ``roller-twin demo`` assembles it (:func:`~.config.twin_sections`) and validated
  (:class:`~.config.LoopConfig`);
- :mod:`.loop` — :class:`~.loop.ClosedLoop` and :func:`~.loop.run_loop`: the loop in-process,
  with the message semantics of the sim-time ``twin``;
- :mod:`.sinks` — what takes its messages: :class:`~.sinks.Collector`, :class:`~.sinks.BagSink`;
- :mod:`.run` — :func:`~.run.run_closed_loop`: one run with either engine (``loop``, or ``ros``:
  the ROS twin's nodes of :mod:`roller_twin.nodes`), recorded, with progress and a live view.

The ROS twin (:mod:`roller_twin.nodes`) is a set of thin shells over the same modules (topics:
:mod:`roller_twin.topics`). :mod:`roller_twin.loop` keeps the loop's public names in one import.
Nothing here imports rclpy (:mod:`.run` only with the ``ros`` engine); this ``__init__`` imports
nothing, so that the nodes can use :mod:`.scenario` without the loop.
"""
