"""Per-run measurement science: from a run's canonical signals to its metrics.

Pure functions of arrays, one idea per module:

* :mod:`brake_campaign.process.events` light-barrier pulses and sub-sample edge times
* :mod:`brake_campaign.process.calibration` Correvit dropouts and the 5 m calibration factor
* :mod:`brake_campaign.process.metrics` braking distance, MFDD, VI, delays, corrections
* :mod:`brake_campaign.process.pressure` brake-pressure rise, gradient, release
* :mod:`brake_campaign.process.abs_state` p_ABS and release phases per wheel
* :mod:`brake_campaign.process.slip` braking slip and friction use
* :mod:`brake_campaign.process.damper` damper velocity and the strategy actually run
* :mod:`brake_campaign.process.rim_inverse` contact-patch forces from the measuring rim
* :mod:`brake_campaign.process.wheel_load` wheel-load statistics during braking
* :mod:`brake_campaign.process.nuisance` Table 2.1 parameters and the held-constant check
* :mod:`brake_campaign.process.driver` steering-wheel angle, clutch time and gear (Table 2.1)
* :mod:`brake_campaign.process.uncertainty`, :mod:`brake_campaign.process.abort`,
  :mod:`brake_campaign.process.qc` error budget, abort reasons, QC codes
* :mod:`brake_campaign.process.rim_transfer` the rim's transfer function (measured or model)
* :mod:`brake_campaign.process.air` air density and wind components from the weather
* :mod:`brake_campaign.process.run` :func:`process_run`, the one entry point

The names below are imported when first used, so that a module of this package (the air
density of the weather reader, say) loads without the rest of it.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from brake_campaign.process.columns import EVENT_KINDS as EVENT_KINDS
    from brake_campaign.process.columns import RUN_COLUMNS as RUN_COLUMNS
    from brake_campaign.process.columns import columns_toml as columns_toml
    from brake_campaign.process.options import ProcessOptions as ProcessOptions
    from brake_campaign.process.qc import QC_CODES as QC_CODES
    from brake_campaign.process.run import RunResult as RunResult
    from brake_campaign.process.run import process_run as process_run

#: public name -> the module that defines it
_EXPORTS = {
    "EVENT_KINDS": "columns", "RUN_COLUMNS": "columns", "columns_toml": "columns",
    "ProcessOptions": "options", "QC_CODES": "qc", "RunResult": "run", "process_run": "run",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(import_module(f"brake_campaign.process.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'brake_campaign.process' has no attribute {name!r}")
