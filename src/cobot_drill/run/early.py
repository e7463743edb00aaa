"""What a script runs before its heavy imports (docs/index.md); imports nothing heavy."""

from __future__ import annotations

import signal


def hold_signals(name: str) -> None:
    """Hold Ctrl-C and SIGTERM while a script (``name`` "__main__") imports: cli.run takes them
    (one line, 130); in a worker process ("__mp_main__") Ctrl-C, which the parent handles."""
    if name == "__main__":
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    elif name == "__mp_main__":
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
