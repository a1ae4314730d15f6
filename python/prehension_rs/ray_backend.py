"""Evaluation of populations on a Ray cluster, with the same fitness as the local pool.

:class:`RayEvaluator` has the part of :class:`~prehension_rs.Evaluator`'s interface that
the run loop uses (``n_params``, ``evaluate_trials``; and ``evaluate``), so ``evolve(...,
backend="ray")`` keeps the GA, the checkpoints and the logs on the driver exactly as with
the local backend and only moves the evaluation.

- **Actors, config once.** Each actor holds one native ``Evaluator`` built once from the
  resolved config text (actor state) with its own rayon pool of ``threads`` threads, and
  reserves that many CPUs. A generation sends genomes only.
- **Chunking.** The genomes of a call are split into one contiguous chunk per actor, sized
  in proportion to the actor's threads. Inside an actor the native pool balances the
  chunk's genome x trial tasks (80 genomes x 18 trials = 1440 tasks per paper
  generation), so more, smaller chunks would only add round trips and lower each pool's
  parallelism; one call per actor per generation keeps Ray's share to a few
  milliseconds. By default there is one actor per node holding all its CPUs.
- **Identical results.** The native evaluation of a genome does not depend on which
  genomes share its call nor on the thread count, and chunk results are put back at
  their chunk's offsets, so the fitness array is bit-identical to the local backend's.
- **Lost workers.** A chunk whose actor dies (``RayActorError``, including
  ``ActorDiedError`` and a lost node) is re-run on a fresh actor; its result is stored once,
  by chunk index, so nothing is lost or counted twice. After ``max_chunk_attempts``
  failures of one chunk the call raises :class:`RayBackendError`.
- **Versions.** Every actor reports ``prehension_rs.__version__`` and the SHA-256 of the
  config as *its* build resolves it; the driver refuses any difference from its own
  (:class:`WorkerMismatchError`), before any genome is evaluated.

Ray is optional (``pip install 'prehension-rs[ray]'``); it is imported only when a
:class:`RayEvaluator` is made.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import socket
import threading
from collections.abc import Mapping, Sequence
from typing import Any, Optional

import numpy as np
import numpy.typing as npt

from prehension_rs._native import (
    ConfigError,
    Evaluator,
    GenomeError,
    PrehensionError,
    __version__,
)
from prehension_rs.config import ConfigSource, as_config

__all__ = [
    "INSTALL_HINT",
    "ChunkWorker",
    "RayBackendError",
    "RayEvaluator",
    "WorkerMismatchError",
    "check_plan",
    "check_worker_reports",
    "chunk_bounds",
    "import_ray",
]

#: What to run when Ray is missing.
INSTALL_HINT = "pip install 'prehension-rs[ray]'"


class RayBackendError(PrehensionError):
    """Ray is missing, the cluster does not answer, or a chunk failed too often."""


class WorkerMismatchError(RayBackendError):
    """A Ray worker runs another prehension-rs version, or resolves the config differently."""


def chunk_bounds(n: int, weights: Sequence[int]) -> list[tuple[int, int]]:
    """Contiguous ``[start, stop)`` slices of ``range(n)``, one per weight, sized in
    proportion to the weights (largest remainders first, earlier chunks on ties).

    Slices may be empty when ``n`` is smaller than the number of weights.
    """
    if not weights or any(w <= 0 for w in weights):
        raise ValueError(f"weights must be positive, got {list(weights)}")
    total = sum(weights)
    exact = [n * w / total for w in weights]
    sizes = [int(x) for x in exact]
    order = sorted(range(len(weights)), key=lambda i: (-(exact[i] - sizes[i]), i))
    for i in order[: n - sum(sizes)]:
        sizes[i] += 1
    bounds, start = [], 0
    for size in sizes:
        bounds.append((start, start + size))
        start += size
    return bounds


def check_worker_reports(
    reports: Sequence[Mapping[str, Any]], *, version: str, digest: str
) -> None:
    """Refuse workers whose version or config digest differs from the driver's."""
    for report in reports:
        where = f"{report.get('host', '?')} (pid {report.get('pid', '?')})"
        if report.get("version") != version:
            raise WorkerMismatchError(
                f"Ray worker on {where} runs prehension-rs {report.get('version')!r}, "
                f"the driver runs {version!r}; install the same version on every node"
            )
        if report.get("config_sha256") != digest:
            raise WorkerMismatchError(
                f"Ray worker on {where} resolves the config differently from the driver "
                "(another build of prehension-rs?); install the same build on every node"
            )


class ChunkWorker:
    """The body of a Ray actor: one native Evaluator, built once, used for every chunk.

    The class :class:`RayEvaluator` makes its actors of (``RayEvaluator.worker``). A subclass
    may wrap ``evaluate`` and ``evaluate_trials`` (to log, time or fail them) and must
    return what they return; ``report`` is how the driver checks the worker's build.
    """

    def __init__(self, config: ConfigSource, threads: int) -> None:
        config = as_config(config)
        self._evaluator = Evaluator(config, threads)
        self._digest = config.digest()

    def report(self) -> dict[str, Any]:
        return {
            "version": __version__,
            "config_sha256": self._digest,
            "n_params": self._evaluator.n_params,
            "n_trials": self._evaluator.n_trials,
            "threads": self._evaluator.threads,
            "host": socket.gethostname(),
            "pid": os.getpid(),
        }

    def evaluate(self, genes: npt.NDArray[Any]) -> npt.NDArray[np.float64]:
        return self._evaluator.evaluate(genes)

    def evaluate_trials(
        self,
        genes: npt.NDArray[Any],
        bounds: Optional[Sequence[float]] = None,
        orders: Optional[Sequence[Sequence[int]]] = None,
    ) -> Mapping[str, Any]:
        return self._evaluator.evaluate_trials(genes, bounds=bounds, orders=orders)


def import_ray() -> Any:
    """The ``ray`` module; RayBackendError saying how to install it if it is missing."""
    try:
        return importlib.import_module("ray")
    except ImportError:
        raise RayBackendError(
            f"--backend ray needs Ray, which is not installed: {INSTALL_HINT}"
        ) from None


def _probe(address: str, timeout_s: float) -> None:
    """Fail fast when nothing listens at ``HOST:PORT`` (ray.init would retry for minutes)."""
    target = address.split("://", 1)[-1]
    host, sep, port_text = target.rpartition(":")
    if not sep or not host or not port_text.isdigit():
        raise RayBackendError(
            f"--address {address!r}: expected auto or HOST:PORT (the head's GCS port, "
            "6379 unless `ray start --head --port` said otherwise)"
        )
    try:
        socket.create_connection((host.strip("[]"), int(port_text)), timeout=timeout_s).close()
    except OSError as exc:
        reason = "timed out" if isinstance(exc, socket.timeout) else (exc.strerror or str(exc))
        raise RayBackendError(
            f"no Ray cluster answers at {target} ({reason} within {timeout_s:g} s); "
            "start one with `ray start --head` or check --address"
        ) from None


def _connect(ray: Any, address: Optional[str], timeout_s: float) -> bool:
    """Connect to (or start) Ray within ``timeout_s``; True if this call initialised it."""
    if ray.is_initialized():
        return False
    where = "a local Ray instance" if address is None else f"Ray at {address}"
    outcome: dict[str, BaseException] = {}

    def init() -> None:
        try:
            ray.init(address=address, logging_level="ERROR", log_to_driver=False)
        except BaseException as exc:  # handed to the caller's thread
            outcome["error"] = exc

    if address in (None, "auto"):
        # In this thread: a local instance's processes die with the thread that started
        # them (PR_SET_PDEATHSIG), and Ray bounds the search for an existing cluster.
        init()
    else:
        _probe(address, min(timeout_s, 5.0))
        # ray.init retries an address that accepts connections but is no Ray head for
        # minutes; a daemon thread bounds the wait (and does not keep the process alive).
        thread = threading.Thread(target=init, name="ray-init", daemon=True)
        thread.start()
        thread.join(timeout_s)
        if thread.is_alive():
            raise RayBackendError(f"{where} did not answer within {timeout_s:g} s; check --address")
    if "error" in outcome:
        message = " ".join(str(outcome["error"]).split()) or type(outcome["error"]).__name__
        raise RayBackendError(f"cannot connect to {where}: {message}")
    return True


def check_plan(threads: Optional[int], actors: Optional[int]) -> None:
    """ConfigError unless ``threads`` and ``actors`` are None or integers in range: threads
    bounded like a local Evaluator's (1024), actors to 2**20, before Ray is asked for actors
    that no node could place (it would wait for them until ``start_timeout_s``)."""
    for name, value, most in (("threads", threads, 1024), ("actors", actors, 1 << 20)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= most
        ):
            raise ConfigError(f"{name} must be an integer in [1, {most}], got {value!r}")


class RayEvaluator:
    """Evaluates populations on Ray actors; same results as ``Evaluator(config)``.

    ``address``: ``None`` (connect to the cluster in ``RAY_ADDRESS`` or started on this
    machine, else start a local one), ``"auto"`` (an existing cluster only) or
    ``HOST:PORT``. An already initialised Ray is used as it is. ``threads`` is the threads
    (and CPUs) of each actor; ``actors`` how many. Both ``None``: one actor per alive node
    with all its CPUs. Only ``threads``: as many actors as the cluster's CPUs hold. Only
    ``actors``: the cluster's CPUs shared among them. Give both to leave room for other
    runs on the same cluster.

    ``worker`` is the class of the actors' body: a subclass of RayEvaluator may name its
    own :class:`ChunkWorker` subclass there (the tests use one whose actor dies on its
    first chunk, to check that a lost worker changes no result).
    """

    #: The body of every actor (see :class:`ChunkWorker`).
    worker: type[ChunkWorker] = ChunkWorker

    def __init__(
        self,
        config: ConfigSource,
        threads: Optional[int] = None,
        *,
        address: Optional[str] = None,
        actors: Optional[int] = None,
        connect_timeout_s: float = 60.0,
        start_timeout_s: float = 300.0,
        max_chunk_attempts: int = 4,
    ) -> None:
        check_plan(threads, actors)
        self._ray = import_ray()
        self._config = as_config(config)
        self._digest = self._config.digest()
        self._start_timeout_s = start_timeout_s
        self._max_attempts = max(1, max_chunk_attempts)
        self._owns_ray = _connect(self._ray, address, connect_timeout_s)
        self._remote = self._ray.remote(self.worker)
        self._config_ref = self._ray.put(self._config)
        self._actors: list[Any] = []
        self._threads: list[int] = []
        try:
            self._threads = self._plan(threads, actors)
            self._actors = [self._new_actor(t) for t in self._threads]
            reports = self._ready(self._actors)
        except BaseException:
            self.close()
            raise
        self.n_params: int = int(reports[0]["n_params"])
        self.n_trials: int = int(reports[0]["n_trials"])
        self.reports: list[dict[str, Any]] = reports

    # --- setup ---------------------------------------------------------------------------

    def _plan(self, threads: Optional[int], actors: Optional[int]) -> list[int]:
        cpus = int(self._ray.cluster_resources().get("CPU", 0))
        if cpus < 1:
            raise RayBackendError("the Ray cluster has no CPUs")
        if threads is not None and actors is not None:
            return [threads] * actors
        if threads is not None:
            return [threads] * max(1, cpus // threads)
        if actors is not None:
            return [max(1, cpus // actors)] * actors
        nodes = [
            int(node["Resources"].get("CPU", 0))
            for node in self._ray.nodes()
            if node.get("Alive") and node.get("Resources", {}).get("CPU", 0) >= 1
        ]
        return nodes or [cpus]

    def _new_actor(self, threads: int) -> Any:
        # No automatic restarts: a lost actor is replaced by _run, which decides where the
        # chunk goes and how often it may fail.
        return self._remote.options(num_cpus=threads, max_restarts=0).remote(
            self._config_ref, threads
        )

    def _ready(self, actors: Sequence[Any]) -> list[dict[str, Any]]:
        ray = self._ray
        refs = [actor.report.remote() for actor in actors]
        _, pending = ray.wait(refs, num_returns=len(refs), timeout=self._start_timeout_s)
        if pending:
            need = sum(self._threads)
            raise RayBackendError(
                f"{len(pending)} of {len(refs)} Ray actors did not start within "
                f"{self._start_timeout_s:g} s ({need} CPUs requested, "
                f"{ray.available_resources().get('CPU', 0):g} free); lower --actors/--threads"
            )
        try:
            reports: list[dict[str, Any]] = ray.get(refs)
        except ray.exceptions.RayError as exc:
            raise RayBackendError(
                f"a Ray worker cannot start prehension_rs (is prehension-rs {__version__} "
                f"installed on every node?): {_one_line(exc)}"
            ) from None
        check_worker_reports(reports, version=__version__, digest=self._digest)
        return reports

    # --- evaluation ----------------------------------------------------------------------

    @property
    def threads(self) -> int:
        """Threads of all actors together."""
        return sum(self._threads)

    @property
    def actors(self) -> int:
        """Number of actors."""
        return len(self._actors)

    def evaluate(self, genes: npt.NDArray[Any]) -> npt.NDArray[np.float64]:
        """Fitness (n,) of a population, bit-identical to the local ``Evaluator``'s."""
        parts = self._run("evaluate", genes)
        return np.concatenate(parts) if parts else np.empty(0, dtype=np.float64)

    def evaluate_trials(
        self,
        genes: npt.NDArray[Any],
        bounds: Optional[Sequence[float]] = None,
        orders: Optional[Sequence[Sequence[int]]] = None,
    ) -> dict[str, npt.NDArray[Any]]:
        """Per-trial details of ``genes``, chunked like :meth:`evaluate` (the best genomes of
        concurrent replications spread over the actors); the same arrays as the local
        ``Evaluator``'s, with ``bounds`` its early termination too, and with ``orders`` (one
        row of trial indices per genome, chunked like the genomes) its trial orders."""
        if orders is not None and bounds is None:
            raise GenomeError(
                "orders needs bounds: the trial order matters only to early termination"
            )
        per_genome: list[Sequence[Any]] = [] if bounds is None else [self._bounds(genes, bounds)]
        if orders is not None:
            per_genome.append(self._orders(genes, orders))
        parts = self._run("evaluate_trials", genes, *per_genome)
        if len(parts) == 1:
            first: dict[str, npt.NDArray[Any]] = parts[0]
            return first
        return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}

    @staticmethod
    def _bounds(genes: npt.NDArray[Any], bounds: Sequence[float]) -> list[float]:
        """``bounds`` as floats, one per genome (checked here, so that a bad one fails before
        any chunk is sent and with the local evaluator's message)."""
        try:
            values = [float(b) for b in bounds]
        except (TypeError, ValueError):
            values = []
        if len(values) != len(genes):
            raise GenomeError(
                f"bounds must be a sequence of {len(genes)} floats, one per genome, got {bounds!r}"[
                    :200
                ]
            )
        return values

    def _orders(self, genes: npt.NDArray[Any], orders: Sequence[Sequence[int]]) -> list[list[int]]:
        """``orders`` as lists of ints, one row of ``n_trials`` per genome (checked here, like
        :meth:`_bounds`; whether each row is a permutation is checked by the actors)."""
        try:
            rows = [[int(i) for i in row] for row in orders]
        except (TypeError, ValueError):
            rows = []
        if len(rows) != len(genes) or any(len(row) != self.n_trials for row in rows):
            raise GenomeError(
                f"orders must be {len(genes)} rows of {self.n_trials} trial indices, one row "
                f"per genome, got {orders!r}"[:200]
            )
        return rows

    def _run(self, method: str, genes: npt.NDArray[Any], *per_genome: Sequence[Any]) -> list[Any]:
        """Run ``method`` on one contiguous chunk of ``genes`` per actor, sized in proportion
        to its threads (with the chunk's share of each of ``per_genome``, one item per genome:
        the early-termination bounds, the trial orders); returns the results of the non-empty
        chunks, in order."""
        ray = self._ray
        genes = np.ascontiguousarray(genes)
        bounds = chunk_bounds(len(genes), self._threads)
        results: dict[int, Any] = {}
        attempts = dict.fromkeys(range(len(bounds)), 0)
        in_flight: dict[Any, int] = {}

        def submit(i: int) -> None:
            start, stop = bounds[i]
            attempts[i] += 1
            call = getattr(self._actors[i], method)
            extra = [values[start:stop] for values in per_genome]
            in_flight[call.remote(genes[start:stop], *extra)] = i

        for i, (start, stop) in enumerate(bounds):
            if stop > start:
                submit(i)
        while in_flight:
            done, _ = ray.wait(list(in_flight), num_returns=1)
            i = in_flight.pop(done[0])
            try:
                result = ray.get(done[0])
            except ray.exceptions.RayActorError as exc:
                if attempts[i] >= self._max_attempts:
                    raise RayBackendError(
                        f"chunk {i} failed {attempts[i]} times, its worker died each time: "
                        f"{_one_line(exc)}"
                    ) from None
                self._replace(i)
                submit(i)
                continue
            except ray.exceptions.RayTaskError as exc:
                cause = exc.cause if isinstance(exc.cause, BaseException) else exc
                raise cause from None
            results[i] = result  # each chunk has one task in flight at most: stored once
        return [results[i] for i in sorted(results)]

    def _replace(self, i: int) -> None:
        old = self._actors[i]
        with contextlib.suppress(Exception):  # already gone
            self._ray.kill(old, no_restart=True)
        actor = self._new_actor(self._threads[i])
        self._actors[i] = actor
        self.reports[i] = self._ready([actor])[0]

    # --- teardown ------------------------------------------------------------------------

    def close(self) -> None:
        """Stop the actors (and Ray, if this evaluator started or connected it)."""
        ray = self._ray
        for actor in self._actors:
            with contextlib.suppress(Exception):
                ray.kill(actor, no_restart=True)
        self._actors = []
        if self._owns_ray and ray.is_initialized():
            ray.shutdown()
            self._owns_ray = False

    def __enter__(self) -> RayEvaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text[:300] + ("..." if len(text) > 300 else "") if text else type(exc).__name__
