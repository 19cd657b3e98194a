"""The console's file-descriptor limit: every connection is one, and the usual soft limit
(1,024) is far below the hard one most systems allow."""

from __future__ import annotations

import logging
import resource

log = logging.getLogger(__name__)

#: what to ask for when the hard limit is unlimited (some systems refuse an unlimited soft one)
UNLIMITED_TARGET = 65536


def raise_fd_limit() -> int:
    """Raise the soft RLIMIT_NOFILE to the hard one; returns the soft limit in force after."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    target = UNLIMITED_TARGET if hard == resource.RLIM_INFINITY else hard
    if soft != resource.RLIM_INFINITY and soft < target:
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
            soft = target
        except (OSError, ValueError) as exc:  # a platform cap below the hard limit (macOS: OPEN_MAX)
            log.warning("could not raise the open-file limit from %d to %d: %s", soft, target, exc)
    return soft
