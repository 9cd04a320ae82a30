"""The served models and their version, refit in the background as their dataset grows.

A reader takes ``current`` (one reference, swapped atomically): a request is answered
by one model version from start to end, whatever a refit does meanwhile. The worker
thread looks at the dataset every ``period`` seconds (or at once on ``trigger``); when
it holds new tasks (or ``since`` changed), it refits (refit.py) and swaps the models in
only when the refit was kept, writing them to ``<refit_dir>/v<k>`` first. No ROS here.
"""
from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tail_ilc_ff.models.model_set import ModelSet, save_models
from tail_ilc_ff.serving.refit import RefitSettings, Refitter


@dataclass(frozen=True)
class Served:
    models: ModelSet | None
    version: str          # <model directory name>@<k>: k refits kept since it was loaded


class ModelKeeper:
    def __init__(self, models: ModelSet | None, path: str, log: Callable[[str], None] = print):
        self.log, self.on_swap = log, None
        self.dataset, self.period, self.refit_dir = Path(), 1.0, ""
        self.current = Served(models, self._name(path, 0))
        self.path, self.refits = path, 0
        self.last: dict = {}             # the last refit's summary
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._refitter: Refitter | None = None
        self._seen: tuple = ()
        self._empty_baseline = False

    @staticmethod
    def _name(path: str, k: int) -> str:
        return f"{Path(path).name or 'none'}@{k}"

    def replace(self, models: ModelSet | None, path: str) -> None:
        """Serve other models (a reload): version 0 of them, their own refit baseline."""
        with self._lock:
            self.current = Served(models, self._name(path, 0))
            self.path, self.refits, self._refitter, self._seen = path, 0, None, ()
            self._empty_baseline = False   # a reloaded model was trained on what is there
        self._wake.set()

    def watch(self, dataset: str, settings: Callable[[], RefitSettings], refit_dir: str = "",
              on_swap: Callable[[Served, RefitSettings], None] | None = None) -> None:
        """Refit from ``dataset`` on every ``step``; ``settings()`` is read every time,
        ``on_swap`` told of every kept refit."""
        self.dataset, self.settings = Path(dataset), settings
        self.refit_dir, self.on_swap = refit_dir, on_swap
        # a dataset that does not exist yet: every task it will hold is new to the model
        self._empty_baseline = not (self.dataset / "manifest.json").exists()

    def start(self, dataset: str, settings: Callable[[], RefitSettings], period: float,
              refit_dir: str, on_swap: Callable[[Served, RefitSettings], None] | None = None
              ) -> None:
        """``watch``, a ``step`` every ``period`` seconds in a thread of its own."""
        self.watch(dataset, settings, refit_dir, on_swap)
        self.period = period
        self._thread = threading.Thread(target=self._run, name="refit", daemon=True)
        self._thread.start()

    @property
    def known_tasks(self) -> int:
        """Tasks of the dataset read so far (0 before the first look)."""
        refitter = self._refitter
        return len(refitter.tasks) if refitter is not None else 0

    def trigger(self) -> None:
        """Look at the dataset now (a changed ``since``, a request)."""
        self._wake.set()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.step()
            except Exception as exc:  # noqa: BLE001 - a bad record or disk keeps us serving
                self.last = {"accepted": False, "message": f"refit failed: {exc!r}"}
                self.log(f"refit failed: {exc!r}\n{traceback.format_exc()}")
            self._wake.wait(self.period)
            self._wake.clear()

    def step(self) -> dict | None:
        """One look at the dataset: a refit when it grew or ``since`` changed; its
        summary (None when there was nothing to do)."""
        served = self.current
        if served.models is None or not (self.dataset / "manifest.json").exists():
            return None
        settings = self.settings()
        if self._refitter is None:
            # the models were fitted on what the dataset holds when they are first served
            self._refitter = Refitter(self.dataset, served.models.models,
                                      set() if self._empty_baseline else None)
            self._refitter.update()
            self.log(f"refit baseline: {len(self._refitter.fitted_ids)} tasks of {self.dataset}")
            if not self._empty_baseline:
                self._seen = (len(self._refitter.tasks), settings.since)
                return None
        self._refitter.update()
        seen = (len(self._refitter.tasks), settings.since)
        if seen == self._seen:
            return None
        self._seen = seen
        outcome = self._refitter.refit(settings)
        last = {**outcome.summary(), "time": time.time(), "since": settings.since}
        if outcome.accepted:
            for model in outcome.models.values():
                model.warm_up()
            with self._lock:
                if self.current is not served:   # reloaded meanwhile: the refit is stale
                    self.last = {**last, "accepted": False, "message": "model reloaded"}
                    return self.last
                k = self.refits + 1
                target = Path(self.refit_dir or f"{self.path}.refits") / f"v{k}"
                save_models(target, outcome.models)
                self._refitter.accept(outcome)
                self.refits = k
                self.current = Served(ModelSet(dict(outcome.models)), self._name(self.path, k))
            last["written"] = str(target)
            if self.on_swap is not None:
                self.on_swap(self.current, settings)
        last["version"] = self.current.version   # what serves after it
        self.last = last      # after the swap: whoever reads it sees the version it made
        self.log(f"{self.current.version}: {outcome.message}")
        return self.last
