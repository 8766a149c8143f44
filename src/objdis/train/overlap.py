"""The next rollout collected beside the update (``train_policy.overlap_update``): at beta = 1 the expert's labels
drive the envs (objdis.train.collect.Collector.drive), so no policy is needed to collect, and a thread steps the
workers through the next rollout while the main thread trains on the last one.

What the trainer gets is what the synchronous loop collects: the same envs stepped with the same labels, the same
rows; the rollout's recurrent states are computed after the update (Collector.states_after) with the weights the
synchronous loop would have collected it with. On 2 cores the update and the workers' stepping then share the
cores instead of taking turns (the workers idle during a synchronous update, the main process while they step).
"""

from __future__ import annotations

import threading


class RolloutAhead:
    """``collector.drive(envs, rollout)`` running in a thread; :meth:`wait` returns its result (or raises what it
    raised), :meth:`cancel` ends it after the step under way and waits for it (the envs are then free to close)."""

    def __init__(self, collector, envs, rollout):
        self.rollout = rollout
        self._stop = threading.Event()
        self._result: tuple | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(collector, envs), name="objdis-rollout-ahead",
                                        daemon=True)
        self._thread.start()

    def _run(self, collector, envs) -> None:
        try:
            self._result = collector.drive(envs, self.rollout, self._stop)
        except BaseException as e:  # noqa: BLE001 - handed to the main thread by wait()
            self._error = e

    def wait(self) -> tuple:
        """The drive's (obs, starts, labels, frames, ended episodes) once the rollout is collected."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        assert self._result is not None
        return self._result

    def cancel(self) -> None:
        self._stop.set()
        self._thread.join()
