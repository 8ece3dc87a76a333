"""Soil stiffness estimation from drum/frame vibration (pure numpy/scipy/numba, no rclpy).

Streaming front end: :class:`roller_twin.estimation.estimator.SoilStiffnessEstimator`
(``process(VibrationBlock) -> [StiffnessEstimate]``, ``flush()``, ``reset()``, ``stats``),
configured by :data:`~roller_twin.estimation.config.ESTIMATOR_PARAMS` /
:class:`~roller_twin.estimation.config.EstimatorConfig` (file: ``config/estimator.yaml``).
Single-threaded; throughput for many bags comes from running bags in parallel.

The algorithm, one module per step (equations and units in each module's docstring, typed
results; the model notes are ``../shared/reference/model_notes.md``):

======================  ==================================================================
``blocks``, ``buffer``  input checks, the sample store of the current stream segment
``segmentation``        1. cycles of the eccentric, the window's excitation summary
``compensation``        1b. a declared sensor chain (``sensor_chain.*``) compensated: re-timing,
                        harmonics divided by the filter's response, thresholds
``impact``              1c. loss of contact behind a declared drum filter: the re-contact
                        impact through the filter, taken out of the samples
``harmonic_fit``        2. harmonic fit of the drum/frame accelerations (drift-free)
``drum_motion``         3. drum displacement and velocity (term-by-term integration)
``contact_force``       4. Fc = Fe + W - md z''_d - mf z''_f, mount model, impacts, contact
``interval_fit``        2-4 as one compiled call: the interval fit the methods work on
``regression``          5. method 1, loop regression (published)
``model_fit``           7. method 3, 3DOF model inverse fit (optional)
``harmonic``            6. method 2, corrected harmonic method; Anderegg & Kaufmann baseline
``methods``             the registry of the methods (the order they run in)
``icmv``, ``modulus``   8. CMV/RMV/CCV, the Lundberg (Evib-like) modulus
``uncertainty``         what ks_uncertainty (1 sigma) includes
``pooling``             9. pooling consecutive consistent intervals
``publish``             10. the publish rule (method, validity, reasons) and pooling applied
``interval``            the interval analysis: the pipeline of steps 1-10 for one window
``estimator``           the streaming front end (continuity, segmentation, publishing)
``mount``               the mount-impedance calibration of the frame term
``records``, ``numerics``, ``config``   typed records, shared compiled numerics, parameters
======================  ==================================================================

Adding a stiffness method (the existing ones are the example): write a module with a function
``my_method(fit, ctx, results) -> MethodResult | None`` (``fit`` the
:class:`~.interval_fit.IntervalFit`: harmonic fit, drum motion, frame term, contact state;
``ctx`` the :class:`~.records.MethodContext`; ``results`` the methods before it), as
:func:`~.regression.regression_method` or :func:`~.harmonic.harmonic_method` do; register it
in :data:`~.methods.METHODS` (its place in the tuple is when it runs); add ``ks_my_method``
and ``cs_my_method`` to ``msg_defs/msg/SoilStiffness.msg`` (appended at the end) and to
:class:`roller_twin.streams.StiffnessEstimate` (nothing else: the bag encoder lays the message
out from its definition, the CSV columns follow the record, bags recorded before decode with
their own schema). The interval pipeline then publishes its
ks/cs in those fields; which method's ks becomes the published ``ks`` is the publish rule's
choice (:mod:`.publish`).
"""
