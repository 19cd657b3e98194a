"""Recordings: a run as a ROS 2 bag (MCAP) that rosbags, PlotJuggler and Foxglove open.

Write with :class:`Recorder`, read back as numpy arrays with :func:`load_recording`; the topics
and their frames are listed in :data:`TOPICS`.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports
from ..compiled import honour_environment

honour_environment()  # TMDC_PURE_PYTHON=1: the Python sources of the compiled modules

if TYPE_CHECKING:
    from .reader import Recording, RecordingError, load_recording
    from .recovery import Recovered, RecoveryError, recover, recover_unfinished
    from .schema import MSG_DEFINITIONS, TOPICS, TopicInfo, make_typestore, topics_markdown
    from .writer import Recorder, RecorderError, specific_force_body

# a run that records needs only the writer; reading (rosbags' AnyReader) loads on first use
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        **dict.fromkeys(("Recording", "RecordingError", "load_recording"), ".reader"),
        **dict.fromkeys(("Recovered", "RecoveryError", "recover", "recover_unfinished"), ".recovery"),
        **dict.fromkeys(("MSG_DEFINITIONS", "TOPICS", "TopicInfo", "make_typestore", "topics_markdown"), ".schema"),
        **dict.fromkeys(("Recorder", "RecorderError", "specific_force_body"), ".writer"),
    },
)

__all__ = [
    "MSG_DEFINITIONS",
    "TOPICS",
    "Recorder",
    "RecorderError",
    "Recording",
    "RecordingError",
    "Recovered",
    "RecoveryError",
    "TopicInfo",
    "load_recording",
    "make_typestore",
    "recover",
    "recover_unfinished",
    "specific_force_body",
    "topics_markdown",
]
