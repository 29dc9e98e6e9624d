"""Periodic progress lines on stderr for long phases that have no natural counter."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

#: Seconds between two progress lines.
HEARTBEAT_SECONDS = 10.0


@contextmanager
def heartbeat(
    what: str, *, every: float = HEARTBEAT_SECONDS, detail: Callable[[], str] | None = None
) -> Iterator[None]:
    """While the block runs, print ``matec: <what>: <n> s elapsed[, detail]`` every ``every`` s.

    Nothing is printed when the block ends sooner, so short runs stay quiet.
    """
    done = threading.Event()
    started = time.monotonic()

    def beat() -> None:
        while not done.wait(every):
            extra = f", {detail()}" if detail else ""
            print(
                f"matec: {what}: {time.monotonic() - started:.0f} s elapsed{extra}",
                file=sys.stderr,
                flush=True,
            )

    thread = threading.Thread(target=beat, name="matec-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
