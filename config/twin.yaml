# Closed loop in one process (node `twin`: simulator + estimator + controller, one executor).
# One section per node; each node also reads its own defaults (config/simulator.yaml,
# config/estimator.yaml, config/controller.yaml list every parameter).
# Use: ros2 run roller_twin twin --ros-args --params-file config/twin.yaml
simulator:
  ros__parameters:
    scenario: dd138_sand_bed     # config/scenarios/dd138_sand_bed.yaml: 100 m heterogeneous sand at 1 m/s
    clock: sim_time              # as fast as possible, /clock published (estimator, controller follow it)
    samples_per_message: 50      # 25 ms blocks: about twice as fast as 20 (1 = one message per sample)
    publish_truth: true
estimator:
  ros__parameters:
    window:
      cycles: 1
controller:
  ros__parameters:
    strategy: decoupling_guard   # keep contact loss below 10 % of a cycle by lowering m0e0
    nominal:
      frequency: 30.0
      eccentric_moment: 2.32
    decoupling_guard:
      action: eccentric_moment
      contact_loss_max: 0.1
