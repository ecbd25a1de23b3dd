"""A worker process's watch on the sweep that started it (standard library only, so that it
runs before the worker has imported anything heavy)."""

from __future__ import annotations

import os
import threading
import time

_started = False


def watch_parent(pid: int, interval_s: float = 0.25) -> None:
    """Exit this process within ``interval_s`` of process ``pid`` ending: a ``kill -9`` of a
    sweep leaves no worker computing for nobody. Idempotent; a no-op in ``pid`` itself."""
    global _started
    if _started or pid == os.getpid():
        return
    _started = True

    def watch():
        while True:
            time.sleep(interval_s)
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                os._exit(3)
            except PermissionError:  # alive, owned by another user (a reused pid at worst)
                pass
            if os.getppid() == 1 and pid != 1:  # re-parented: the starter (or a nanny) died
                os._exit(3)

    threading.Thread(target=watch, name="frictionride-parent-watch", daemon=True).start()
