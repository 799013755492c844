"""Discrete controllers for the drive: discretisation and sampled-data checks,
second-order sections, and their export as JSON or a self-contained C99 header;
the scheduling table of a controller that follows the link inertia (``scheduled``)."""

from .cheader import c_header_text, export_c_header
from .cheader_scheduled import scheduled_header_text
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
from .export import (
    ExportResult,
    ScheduleExportResult,
    export_controller,
    export_json,
    export_schedule,
    file_format,
    load_sos_json,
)
from .scheduled import (
    ScheduledTable,
    TableChecks,
    read_scheduled_table,
    scheduled_table,
    write_scheduled_table,
)
from .sections import SOS, sos_filter, to_sos

__all__ = [
    "SOS",
    "DiscreteLoopCheck",
    "DiscretisationWarning",
    "ExportResult",
    "ScheduleExportResult",
    "ScheduledTable",
    "TableChecks",
    "FrequencyComparison",
    "c_header_text",
    "compare_discrete",
    "discrete_loop_check",
    "discrete_step",
    "discretize",
    "export_c_header",
    "export_controller",
    "export_json",
    "export_schedule",
    "file_format",
    "load_sos_json",
    "nyquist_ratio",
    "read_scheduled_table",
    "scheduled_header_text",
    "scheduled_table",
    "sos_filter",
    "to_sos",
    "write_scheduled_table",
]
