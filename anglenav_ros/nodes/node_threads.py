"""Threads of a node: a log that never blocks its caller, and the node's executors.

The homing node's control path (bearings, scan, command timer, watchdog) must never
wait on anything a peer or a file controls (docs/safety.md): its log lines go through
:class:`AsyncLog`, and :class:`NodeRunner` spins the file services' helper node on an
executor and thread of their own.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor

__all__ = ["AsyncLog", "NodeRunner"]


class AsyncLog:
    """Log lines without waiting on the log's output (a full pipe, a slow terminal).

    Lines go through a bounded queue to a thread of their own; when the queue is full a
    line is dropped and counted.  ``every`` throttles by ``key`` (default: the text).
    """

    def __init__(self, logger: Any, name: str = "node-log", size: int = 256) -> None:
        self._logger = logger
        self._queue: queue.Queue[tuple[str, str] | None] = queue.Queue(size)
        self._last: dict[str, float] = {}
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def __call__(self, level: str, text: str, every: float = 0.0, key: str = "") -> None:
        """Queue ``text`` at ``level`` ("error", "warning", else info); never blocks."""
        if every > 0.0:
            now = time.monotonic()
            k = key or text
            if now - self._last.get(k, -math.inf) < every:
                return
            self._last[k] = now
        try:
            self._queue.put_nowait((level, text))
        except queue.Full:
            self.dropped += 1

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            level, text = item
            try:  # rclpy ties one severity to each call site: one call per level
                if level == "error":
                    self._logger.error(text)
                elif level == "warning":
                    self._logger.warning(text)
                else:
                    self._logger.info(text)
            except Exception:  # noqa: BLE001 - a broken log must not end the node
                pass

    def close(self) -> None:
        """Let the queued lines out and end the thread (waits at most about 2 s)."""
        try:
            self._queue.put(None, timeout=1.0)
        except queue.Full:
            return
        self._thread.join(timeout=1.0)


class NodeRunner:
    """Spins a HomingNode: the control executor, and its ``goal_node``'s executor on a thread.

    ``spin_once`` runs the control path (call it from the main thread, so that signals
    are handled); ``start(background=True)`` spins that one on a thread as well (tests).
    """

    def __init__(self, node: Any, context: Any = None) -> None:
        self.node = node
        self.control = SingleThreadedExecutor(context=context)
        self.control.add_node(node)
        self.goals = SingleThreadedExecutor(context=context)
        self.goals.add_node(node.goal_node)
        self._context = context
        self._running = False
        self._threads: list[threading.Thread] = []

    def _spin(self, executor: SingleThreadedExecutor) -> None:
        while self._running and (self._context.ok() if self._context else rclpy.ok()):
            executor.spin_once(timeout_sec=0.05)

    def start(self, background: bool = False) -> NodeRunner:
        """Start the goal executor's thread (and the control one's with ``background``)."""
        self._running = True
        executors = [self.goals, self.control] if background else [self.goals]
        for executor in executors:
            thread = threading.Thread(target=self._spin, args=(executor,), daemon=True,
                                      name="homing-spin")
            thread.start()
            self._threads.append(thread)
        return self

    def spin_once(self, timeout_sec: float = 0.1) -> None:
        """Run the control path for one callback (or ``timeout_sec``)."""
        self.control.spin_once(timeout_sec=timeout_sec)

    def stop(self) -> None:
        """Stop the threads and both executors (a hung goal thread is left to die)."""
        self._running = False
        for thread in self._threads:
            thread.join(timeout=2.0)
        self.control.shutdown(timeout_sec=1.0)
        self.goals.shutdown(timeout_sec=0.5)
