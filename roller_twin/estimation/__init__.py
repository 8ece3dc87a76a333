"""Soil stiffness estimation from drum/frame vibration (pure numpy/scipy, no rclpy).

Streaming front end: :class:`roller_twin.estimation.estimator.SoilStiffnessEstimator`
(``process(VibrationBlock) -> [StiffnessEstimate]``, ``flush()``, ``reset()``, ``stats``),
configured by :data:`~roller_twin.estimation.config.ESTIMATOR_PARAMS` /
:class:`~roller_twin.estimation.config.EstimatorConfig` (file: ``config/estimator.yaml``).

Modules: ``config`` (parameters), ``preprocess`` (block checks, drift-free harmonic
integration), ``cycles`` (segmentation by the eccentric angle), ``contact_force`` (Fc from
accelerations, impact detection/impulse correction, mount transfer), ``regression`` (method 1,
published), ``harmonic`` (method 2 and the Anderegg & Kaufmann baseline), ``model_fit``
(method 3, 3DOF inverse fit), ``icmv`` (CMV, RMV, CCV), ``modulus`` (Lundberg), ``mount``
(frame term of Fc through the mount model calibrated on the measured frame), ``pooling``
(published ks/cs over the latest consistent intervals), ``analysis`` (one interval),
``estimator`` (streaming), ``kernels`` (the compiled numba implementation of the
per-interval numerics that the modules above call; pure-Python fallback without numba).
"""
