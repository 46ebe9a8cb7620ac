"""Child processes of the tests: how they take Ctrl-C, and which sockets they listen on."""
from __future__ import annotations

import signal


def default_sigint() -> None:
    """In the child before exec (``preexec_fn``): SIGINT back to its default, so that Python turns it into
    KeyboardInterrupt even when the tests run from a background job (which starts with SIGINT ignored, and
    Python keeps it so), as in a terminal."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def loopback_only(pids) -> list:
    """Listening inet sockets of the processes that are not on a loopback address."""
    import psutil
    bad = []
    for pid in pids:
        try:
            conns = psutil.Process(pid).connections(kind="inet")
        except psutil.NoSuchProcess:
            continue
        bad += [(pid, c.laddr) for c in conns if c.status == psutil.CONN_LISTEN and
                c.laddr.ip not in ("127.0.0.1", "::1")]
    return bad
