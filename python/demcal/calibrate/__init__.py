"""Calibration of contact parameters against lab criteria (SPEC §10).

``calibrate(config, out)`` runs a space-filling start and then Gaussian-process-guided
proposals (or the seed's grid steps, ``strategy: grid``) on any ``concurrent.futures``
executor — a spawned local process pool by default, or a Dask cluster — appending every run to
``out/trials.csv`` as it finishes, and resuming from it when called again. See
``docs/calibration.md``.
"""

from demcal.calibrate.config import CalibrationConfig, ExecutorSpec, Parameter, Target, load_config
from demcal.calibrate.driver import calibrate, make_executor
from demcal.calibrate.report import CalibrationResult
from demcal.calibrate.search import misfit, within
from demcal.calibrate.trials import Trial, TrialSpec, TrialTable, run_trial

__all__ = ["calibrate", "load_config", "CalibrationConfig", "CalibrationResult", "Parameter", "Target", "ExecutorSpec", "Trial",
           "TrialSpec", "TrialTable", "run_trial", "make_executor", "misfit", "within"]
