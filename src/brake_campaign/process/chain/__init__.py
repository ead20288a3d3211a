"""The chain of steps of :func:`brake_campaign.process.run.process_run`, one function each.

Every step is a pure function of the run's :class:`~.base.RunInputs` and the frozen results of the
steps before it; it returns a frozen result that carries what it adds to the run's outputs
(its :class:`~.base.Part`: runs-table metrics, QC flags, events, derived channels) and the values
later steps need. A channel that is absent or all NaN makes a step skip what needs it, with a
QC flag that says what could not be computed; no step raises for missing data.

The order, and what each step reads:

=================================================  ==========================================
:func:`.braking.light_barrier_step`                ``light_barrier_v``: the two reflector edges
:func:`.braking.calibration_step`                  edges, ``speed_correvit_mps``: the 5 m
                                                   factor, the calibrated speed
:func:`.braking.kinematics_step`                   calibrated speed: trigger, distance, MFDD,
                                                   VI, standstill
:func:`.braking.pressure_step`                     ``p_bmc_bar``: pressure rise, gradient,
                                                   release
:func:`.wheels.abs_step`                           valve bits: p_ABS and release phases
:func:`.wheels.slip_step`                          calibrated speed, CAN wheel speeds: slip
:func:`.wheels.damper_step`                        suspension travel, damper currents: damper
                                                   velocity, the strategy actually run
:func:`.wheels.rim_step`                           the measuring rim: contact-patch forces,
                                                   friction use, wheel load
:func:`.budget.uncertainty_step`                   the distance's uncertainty budget, the
                                                   abort reason
:func:`.driver.driver_step`                        steering angle, clutch switch, gear code
                                                   (optional CAN messages): the steering over
                                                   the braking, the clutch's uncoupling time,
                                                   the gear checked against the run sheet
:func:`.conditions.nuisance_step`                  disc temperature, weather, run sheet: the
                                                   Table 2.1 parameters
=================================================  ==========================================

:mod:`.base` holds what they share: :class:`~.base.RunInputs` and :class:`~.base.Part`.
"""
