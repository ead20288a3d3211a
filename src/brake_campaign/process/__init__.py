"""Per-run measurement science: from a run's canonical signals to its metrics.

Pure functions of arrays, one idea per module:

* :mod:`.events` light-barrier pulses and sub-sample edge times
* :mod:`.calibration` Correvit dropouts and the 5 m calibration factor
* :mod:`.metrics` braking distance, MFDD, VI, delays, corrections
* :mod:`.pressure` brake-pressure rise, gradient, release
* :mod:`.abs_state` p_ABS and release phases per wheel
* :mod:`.slip` braking slip and friction use
* :mod:`.damper` damper velocity and the strategy actually run
* :mod:`.rim_inverse` contact-patch forces from the measuring rim
* :mod:`.wheel_load` wheel-load statistics during braking
* :mod:`.nuisance` Table 2.1 parameters and the held-constant check
* :mod:`.uncertainty`, :mod:`.abort`, :mod:`.qc` error budget, abort reasons, QC codes
* :mod:`.run` :func:`process_run`, the one entry point
* :mod:`.truth` comparison with a simulated campaign's ground truth
"""

from __future__ import annotations

from brake_campaign.process.columns import EVENT_KINDS, RUN_COLUMNS, columns_toml
from brake_campaign.process.options import ProcessOptions
from brake_campaign.process.qc import QC_CODES
from brake_campaign.process.run import RunResult, process_run

__all__ = ["EVENT_KINDS", "QC_CODES", "RUN_COLUMNS", "ProcessOptions", "RunResult",
           "columns_toml", "process_run"]
