"""Discrete controllers for the drive: discretisation and sampled-data checks,
second-order sections, and their export as JSON or a self-contained C99 header."""

from .cheader import c_header_text, export_c_header
from .discretise import (
    DiscreteLoopCheck,
    DiscretisationWarning,
    FrequencyComparison,
    compare_discrete,
    discrete_loop_check,
    discrete_step,
    discretize,
    nyquist_ratio,
)
from .export import ExportResult, export_controller, export_json, load_sos_json
from .sections import SOS, sos_filter, to_sos

__all__ = [
    "SOS",
    "DiscreteLoopCheck",
    "DiscretisationWarning",
    "ExportResult",
    "FrequencyComparison",
    "c_header_text",
    "compare_discrete",
    "discrete_loop_check",
    "discrete_step",
    "discretize",
    "export_c_header",
    "export_controller",
    "export_json",
    "load_sos_json",
    "nyquist_ratio",
    "sos_filter",
    "to_sos",
]
