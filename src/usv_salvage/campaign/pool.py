"""The local process pool of a campaign: a dead worker costs only its own run, the workers never
outlive the campaign, Ctrl-C and SIGTERM end it cleanly.

Why not `concurrent.futures.ProcessPoolExecutor` (what the engine used): a killed worker breaks
it as a whole, its workers outlive a killed parent, and Ctrl-C printed a traceback from every
worker (measured: docs/decisions.md, "Campaign processes: a pool of our own").

How this pool works:
- K worker processes, started with "spawn" (clean: no inherited threads or Numba state), each
  with its own pipe. The parent hands a worker one chunk of run indices at a time; the worker
  sends back one row per finished run, then "done". So the parent always knows which run a worker
  is on.
- A worker that dies (its process sentinel fires, or its pipe closes) costs exactly the run it
  was on: that run is reported lost (not written, so running the same command again retries it),
  the rest of its chunk goes back to the queue, and a new worker replaces it. The campaign goes on.
- Workers ignore SIGINT: Ctrl-C is the parent's to handle (it stops the workers and saves what is
  done). Each worker also watches the parent (a thread waiting on the parent's process sentinel)
  and exits at once when the parent dies, however it died (SIGKILL, a time-out): no orphans, and
  the resource tracker (which exits when the last process holding its pipe has gone) follows.
- The parent's cleanup (normal end, an exception, Ctrl-C, SIGTERM turned into an exception by the
  engine) terminates the workers (SIGTERM, then SIGKILL after a grace period) and joins them.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from collections import deque
from collections.abc import Iterator, Sequence
from multiprocessing.connection import wait
from typing import Any

# Messages worker -> parent: ("ready",), ("row", row), ("done",), ("interrupt",).
STARTUP_FAILURES_MAX = 3          # consecutive workers dying before "ready": give up
JOIN_GRACE_S = 2.0


class PoolError(RuntimeError):
    """Workers cannot be started (they die before they are ready)."""


def _watch_parent() -> None:
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch() -> None:
        wait([parent.sentinel])
        os._exit(3)   # the parent is gone: nobody will read our results

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def _worker_main(conn: Any, campaign_seed: int, ranges: Any, run_fn: Any) -> None:
    from usv_salvage.campaign.engine import execute_run

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _watch_parent()
    try:
        conn.send(("ready",))
        while True:
            chunk = conn.recv()
            if chunk is None:
                return
            for index in chunk:
                try:
                    row = execute_run(campaign_seed, int(index), ranges, run_fn)
                except KeyboardInterrupt:     # a run function's stand-in for Ctrl-C (tests)
                    conn.send(("interrupt",))
                    return
                conn.send(("row", row))
            conn.send(("done",))
    except (EOFError, BrokenPipeError, OSError):
        return   # the parent closed the pipe: stop


class _Worker:
    def __init__(self, ctx: Any, seed: int, ranges: Any, run_fn: Any) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child, seed, ranges, run_fn),
                                name="usv-salvage-campaign-worker", daemon=True)
        self.proc.start()
        child.close()
        self.ready = False
        self.chunk: deque[int] = deque()    # runs handed out and not yet reported

    def describe_exit(self) -> str:
        code = self.proc.exitcode
        if code is None:
            return "worker died (pipe closed)"
        if code < 0:
            try:
                return f"worker killed by {signal.Signals(-code).name}"
            except ValueError:
                return f"worker killed by signal {-code}"
        return f"worker exited with code {code}"


def run_pool(chunks: Sequence[Sequence[int]], workers: int, seed: int, ranges: Any, run_fn: Any
             ) -> Iterator[tuple[str, Any]]:
    """Yield ("row", row) for every finished run and ("lost", (run_index, reason)) for a run whose
    worker died; see the module docstring."""
    ctx = multiprocessing.get_context("spawn")
    queue: deque[list[int]] = deque(list(c) for c in chunks if len(c))
    pool: list[_Worker] = []
    startup_failures = 0
    try:
        for _ in range(min(workers, len(queue))):
            pool.append(_Worker(ctx, seed, ranges, run_fn))
        while pool:
            for w in pool:
                if w.ready and not w.chunk and queue:
                    w.chunk.extend(queue.popleft())
                    w.conn.send(list(w.chunk))
            busy = [w for w in pool if w.chunk or not w.ready]
            if not busy:
                break   # no work left anywhere
            ready = wait([w.conn for w in busy] + [w.proc.sentinel for w in busy])
            for w in busy:
                dead = False
                if w.conn in ready:
                    try:
                        while w.conn.poll():
                            msg = w.conn.recv()
                            if msg[0] == "ready":
                                w.ready = True
                                startup_failures = 0
                            elif msg[0] == "row":
                                row = msg[1]
                                if w.chunk and w.chunk[0] == row["run_index"]:
                                    w.chunk.popleft()
                                yield "row", row
                            elif msg[0] == "interrupt":
                                raise KeyboardInterrupt
                    except (EOFError, ConnectionResetError, OSError):
                        dead = True
                if w.proc.sentinel in ready and not w.proc.is_alive():
                    dead = True
                if dead:
                    w.proc.join(JOIN_GRACE_S)
                    reason = w.describe_exit()
                    pool.remove(w)
                    w.conn.close()
                    if not w.ready:
                        startup_failures += 1
                        if startup_failures >= STARTUP_FAILURES_MAX:
                            raise PoolError(f"campaign workers cannot start ({reason}, "
                                            f"{startup_failures} times in a row)")
                    if w.chunk:
                        lost = w.chunk.popleft()
                        yield "lost", (int(lost), reason)
                        if w.chunk:
                            queue.appendleft(list(w.chunk))
                    if queue and len(pool) < workers:
                        pool.append(_Worker(ctx, seed, ranges, run_fn))
        for w in pool:      # a normal end: ask each worker to stop
            try:
                w.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
    finally:
        _stop(pool)


def _stop(pool: list[_Worker]) -> None:
    """Terminate and join every worker (SIGTERM, then SIGKILL after the grace period)."""
    for w in pool:
        if w.proc.is_alive():
            try:
                w.proc.join(0.0 if w.chunk else 0.5)
            except Exception:  # noqa: BLE001
                pass
        if w.proc.is_alive():
            w.proc.terminate()
    for w in pool:
        w.proc.join(JOIN_GRACE_S)
        if w.proc.is_alive():
            w.proc.kill()
            w.proc.join(JOIN_GRACE_S)
        try:
            w.conn.close()
        except OSError:
            pass
