"""Response models of the REST API: every JSON body's fields with their types, units and frames
(``/openapi.json``, ``/docs``). Each is built from the dict its handler returns and written back
unchanged (see :class:`.common.Body`)."""

from ...live.status import Failsafe, KillRecord, LinkStatus, LoopView, Status
from .common import Body, Number, returns
from .comparison import AbMetrics, AbRow, ActiveReference, KeptReference, Overlay, References, SimulatedBeside, UploadedLog
from .events import InjectedEvent, LiveMetrics, StepResult, TimelineEvent
from .files import Job, Recording, SweepResult, SweepSpec, TelemetryRows
from .gains import GainDiff, GainsApplied, GainSpec, GainsView, ProfileLoaded, ProfilePreview, ProfileSaved, TunedLoaded
from .session import GainChange, KillAnswer, NoLink, PilotAnswer, PlantAnswer, PresetAnswer, Reproduction, SessionState, Setpoint

__all__ = [
    "AbMetrics",
    "AbRow",
    "ActiveReference",
    "Body",
    "Failsafe",
    "GainChange",
    "GainDiff",
    "GainSpec",
    "GainsApplied",
    "GainsView",
    "InjectedEvent",
    "Job",
    "KeptReference",
    "KillAnswer",
    "KillRecord",
    "LinkStatus",
    "LiveMetrics",
    "LoopView",
    "NoLink",
    "Number",
    "Overlay",
    "UploadedLog",
    "PilotAnswer",
    "PlantAnswer",
    "PresetAnswer",
    "ProfileLoaded",
    "ProfilePreview",
    "ProfileSaved",
    "Recording",
    "References",
    "Reproduction",
    "SessionState",
    "Setpoint",
    "SimulatedBeside",
    "Status",
    "StepResult",
    "SweepResult",
    "SweepSpec",
    "TelemetryRows",
    "TimelineEvent",
    "TunedLoaded",
    "returns",
]
