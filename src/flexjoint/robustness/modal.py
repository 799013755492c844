"""Former home of the modal batch step metrics, now :mod:`flexjoint.analysis.modal`.

The module moved to ``analysis`` so that the design job (which ``robustness``
builds on) can use it too; this name is kept so that existing imports work.
Patch constants (e.g. ``MODAL_COND_MAX``) on :mod:`flexjoint.analysis.modal`.

Examples
--------
>>> from flexjoint.robustness.modal import batch_step_metrics
>>> batch_step_metrics.__module__
'flexjoint.analysis.modal'
"""

from __future__ import annotations

from ..analysis.modal import MODAL_COND_MAX, BatchStepMetrics, batch_step_metrics

__all__ = ["MODAL_COND_MAX", "BatchStepMetrics", "batch_step_metrics"]
