"""Type stubs for the compiled core, ``prehension_rs._native`` (Rust, PyO3).

Every physics step, every genome loop and every fitness sum happens in Rust; these
functions release the GIL while they run. A config crosses the boundary as one
:class:`Config`, parsed and validated once in Rust (unknown keys, ranges and types are
checked there). Every config argument is a ``Config`` (used as it is), TOML text (a
``str``), a TOML file (an ``os.PathLike``, read by Python) or nested mappings; anything
else raises ConfigError naming its type.
"""

import os
from collections.abc import Mapping, Sequence
from typing import Any, Optional, TypedDict, Union, final

import numpy as np
import numpy.typing as npt
from typing_extensions import NotRequired

__all__ = [
    "HELD_MIN_RUN_STEPS",
    "OUTCOME_FIELDS",
    "Config",
    "ConfigError",
    "Evaluator",
    "GenomeError",
    "PrehensionError",
    "__version__",
    "config_schema",
    "hill_muscle_force",
    "max_genomes",
    "merge_layers",
    "model_info",
    "record_ceiling",
    "run_ceiling",
    "thread_limit",
]

__version__: str

#: What a config argument may be: a Config, TOML text, a TOML file's path, or nested mappings.
_ConfigArg = Union["Config", str, os.PathLike[str], Mapping[str, Any]]

#: Consecutive scored grasp steps a trial needs, with a grasp at its last step, to count as
#: ``held`` in ``Evaluator.evaluate_trials`` (100: a hold, not a flick).
HELD_MIN_RUN_STEPS: int

# The dicts the functions below return, key by key (tests/test_stub.py checks every key and
# dtype against what the compiled module returns).
_F64 = npt.NDArray[np.float64]
_I64 = npt.NDArray[np.int64]
_Bool = npt.NDArray[np.bool_]

class _OutcomeArrays(TypedDict):
    """Every ``OUTCOME_FIELDS`` array, in the core's order: per trial of the scripted
    ceiling (``run_ceiling``), or (n, n_trials) in an evaluation."""

    fitness: _F64
    reach: _F64
    grasp_steps: _I64
    longest_grasp_run: _I64
    first_grasp_step: _I64
    grasped_at_end: _Bool
    held: _Bool
    min_distance_m: _F64
    final_height_m: _F64
    fell: _Bool
    diverged: _Bool

class _TrialOutcomes(_OutcomeArrays):
    """An evaluation's outcome arrays, (n, n_trials), plus each genome's ``total`` (n,) and,
    with bounds, which genomes ``stopped`` (n,)."""

    total: _F64
    stopped: NotRequired[_Bool]

class _TrialRecord(TypedDict):
    """Every control step of one trial (step-major arrays)."""

    time_s: _F64
    joint_angles: _F64
    link_poses: _F64
    object_pose: _F64
    sensors: _F64
    motors: _F64
    contacts: npt.NDArray[np.uint32]
    table_contacts: npt.NDArray[np.uint32]
    object_contacts: npt.NDArray[np.uint32]
    object_table: _Bool
    distance_m: _F64
    grasp: _Bool
    link_names: list[str]
    outcome: dict[str, Any]

class _LinkInfo(TypedDict):
    name: str
    parent: Optional[int]
    anchor_m: list[float]
    axis: list[float]
    shapes: list[dict[str, Any]]
    in_hand: bool
    touch_sensor: Optional[int]

class _SensorGroupInfo(TypedDict):
    name: str
    offset: int
    size: int
    channels: list[str]

class _TrialObjectInfo(TypedDict):
    kind: str
    name: str
    shape: str
    size_m: list[float]

class _SceneInfo(TypedDict):
    table_top_z_m: float
    table_half_thickness_m: float
    table_centre_xy_m: list[float]
    table_half_extents_m: list[float]
    palm_link: Optional[str]
    trial_objects: list[_TrialObjectInfo]

class _DofInfo(TypedDict):
    name: str
    lo_deg: float
    hi_deg: float
    kind: str

class _SegmentInfo(TypedDict):
    name: str
    mass_kg: float

class _ModelInfo(TypedDict):
    """``model_info``'s dict."""

    links: list[_LinkInfo]
    sensors: list[_SensorGroupInfo]
    scene: _SceneInfo
    dofs: list[_DofInfo]
    segments: list[_SegmentInfo]
    total_mass_kg: float
    n_sensors: int
    n_motors: int
    n_params: int
    n_trials: int

#: Each outcome array's key and numpy dtype, in the core's order (``TrialOutcome``).
OUTCOME_FIELDS: list[tuple[str, str]]

class PrehensionError(Exception):
    """Base class of every error raised by prehension_rs."""

class ConfigError(PrehensionError):
    """A config key is unknown, of the wrong type or out of its allowed range."""

class GenomeError(PrehensionError):
    """A population or parameter array has the wrong dtype, shape or values.

    Also raised for a trial index out of range (the core's ``Index`` error): like a bad
    genome, it is a bad argument to an ``Evaluator`` call.
    """

@final
class Config:
    """The experiment config, complete and validated: every key of every section, the
    paper's value where no layer set one. Immutable; equal configs have equal text."""

    def __new__(cls, source: Optional[_ConfigArg] = None) -> Config:
        """A config from ``source``: ``None`` (the paper's defaults), TOML text, another
        ``Config``, a path or a mapping. Raises ConfigError naming the offending key."""
    @staticmethod
    def from_layers(
        layers: Sequence[tuple[str, Union[str, Mapping[str, Any]]]],
        overrides: Optional[Sequence[str]] = None,
    ) -> Config:
        """Layers merged in order (tables key by key), then ``section.key=value`` overrides
        (the value a TOML literal, or else a string). Each layer is ``(origin, data)``:
        TOML text or nested dicts and lists of str, int, float and bool; ``origin`` names
        it in errors. ConfigError for a ``layers`` that is not such a list, or
        ``overrides`` that are not strings."""
    def to_toml(self) -> str:
        """The complete config as TOML text, every key written: what a run saves."""
    def to_dict(self) -> dict[str, Any]:
        """The complete config as nested dicts (keys of a table sorted)."""
    def get(self, key: str) -> Any:
        """One section (``"trials"``) or key (``"trials.steps"``) as Python data;
        ConfigError naming the sections or keys there are, for an unknown name."""
    def digest(self) -> str:
        """SHA-256 (hex) of :meth:`to_toml`: equal for equal configs."""
    def __eq__(self, other: object, /) -> bool: ...
    def __hash__(self) -> int: ...
    def __reduce__(self) -> tuple[type[Config], tuple[str]]: ...

def merge_layers(
    layers: Sequence[tuple[str, Union[str, Mapping[str, Any]]]],
    overrides: Optional[Sequence[str]] = None,
) -> dict[str, Any]:
    """:meth:`Config.from_layers`'s merge, not resolved: the partial config the layers and
    overrides say, as nested dicts (no default filled). Raises ConfigError for text that is
    not TOML or a malformed override."""

def config_schema() -> list[dict[str, str]]:
    """Every config key, sections in config order, as a dict of strings: ``section``,
    ``section_meaning``, ``key`` (dotted), ``name``, ``unit`` (``""`` for none),
    ``default`` (TOML; ``""`` for the keys of an object table, which have none),
    ``allowed`` (the values validation accepts, with any rule tying the key to others) and
    ``meaning`` (one line). The same table the core's validators check against.
    """

def max_genomes(n_params: int) -> int:
    """The most genomes of ``n_params`` genes one population or batch may hold: their
    decoded parameters (8-byte floats) take at most 2 GiB. ConfigError for an
    ``n_params`` that is not an integer >= 0."""

def thread_limit() -> tuple[int, str]:
    """The largest thread count an ``Evaluator`` takes here (4 per CPU, at most 1024) and
    that rule as errors say it: ``an integer in [1, 8] (at most 4 per CPU, 2 here, and
    1024)``."""

def model_info(toml_text: _ConfigArg) -> _ModelInfo:
    """The model as data: ``dofs`` (list of dicts name/lo_deg/hi_deg/kind, kind one of
    ``"arm"``, ``"finger"``, ``"thumb"``), ``segments`` (list of dicts name/mass_kg: the
    links that have a body, named after their DOF; the massless spacer links between two
    DOFs of one joint are left out), ``total_mass_kg``, ``n_sensors``, ``n_motors``,
    ``n_params``, ``n_trials``; ``links``, the link tree (per link, parents first: ``name``,
    ``parent`` (an index, None: the torso), ``anchor_m`` and ``axis`` of its joint at the zero
    posture, ``shapes`` (dicts of ``kind`` ball/capsule/cuboid/ellipsoid and its sizes, m),
    ``in_hand``, ``touch_sensor`` (0..5 or None)); ``sensors``, the sensor vector's groups
    in order (dicts of ``name``, ``offset``, ``size``: vision, arm_proprio, hand_proprio,
    touch); ``scene``, its geometry (``table_top_z_m``, ``table_half_thickness_m``,
    ``table_centre_xy_m``, ``table_half_extents_m``, ``palm_link``: the link that carries
    the palm; ``trial_objects``: per trial, its object as dicts of ``name``, ``shape`` and
    ``size_m``, the scene's ``test_object`` if it has one, else the training sphere or
    cylinder of ``trials.objects``, and ``kind``, the trial's own training object,
    ``"sphere"`` or ``"cylinder"``: ``trials.objects`` cycled)."""

def hill_muscle_force(
    activation: npt.ArrayLike,
    length: npt.ArrayLike,
    velocity: npt.ArrayLike,
    t_max: npt.ArrayLike,
    config_toml: Optional[_ConfigArg] = None,
) -> npt.NDArray[np.float64]:
    """Eq. 1 of the paper, T_A + T_P + T_V, broadcast over numpy arrays.

    The constants come from the config's ``[muscle]`` section (``None``: the paper's).
    Shapes that do not broadcast raise ValueError; an input or a broadcast result of more
    than 2 GiB raises GenomeError before anything is allocated; an input that is not
    numbers, a NaN or infinite ``activation``, ``length`` or ``velocity``, a ``t_max``
    that is not a finite number > 0, or a force that overflows, raises ConfigError.
    """

@final
class Evaluator:
    """Evaluates populations of genomes on a rayon pool (GIL released).

    ``threads=None`` uses every core; ``threads`` must be an integer from 1 to 4 per CPU
    of this machine and at most 1024 (anything else, a float or a huge int included, raises
    ConfigError). Results are bit-identical for any thread count. An Evaluator belongs to
    the process that made it: after a fork, make a new one in the child (its pool's threads
    do not survive a fork). Any other dtype or shape than documented raises GenomeError
    saying what was expected, and so does a population whose copy would exceed 2 GiB
    (2**30 uint16 genes or 2**28 float64 parameters per call, checked before any copy: a
    broadcast view takes no memory in numpy, its copy would), or whose decoded parameters
    (8 bytes each) or trial outcomes would. A ``trial`` or ``repeats`` that is not an
    integer in its range (a bool included) raises GenomeError.
    """

    def __new__(cls, config_toml: _ConfigArg, threads: Optional[int] = None) -> Evaluator: ...
    @property
    def n_params(self) -> int: ...
    @property
    def n_trials(self) -> int: ...
    @property
    def threads(self) -> int: ...
    def decode(self, genes: npt.NDArray[np.uint16]) -> npt.NDArray[np.float64]:
        """uint16 genes (n, n_params) or (n_params,) -> parameter values, same shape."""
    def encode(self, params: npt.NDArray[np.float64]) -> npt.NDArray[np.uint16]:
        """float64 parameter values -> nearest uint16 genes (each clamped to its range)."""
    def evaluate(self, genes: npt.NDArray[Any]) -> npt.NDArray[np.float64]:
        """Fitness (n,) of a population: uint16 genes or float64 parameters, (n, n_params)."""
    def evaluate_trials(
        self,
        genes: npt.NDArray[Any],
        bounds: Optional[Sequence[float]] = None,
        orders: Optional[Sequence[Sequence[int]]] = None,
    ) -> _TrialOutcomes:
        """Per-trial outcomes, each (n, n_trials): ``fitness`` (this trial's share of F),
        ``reach`` (sum of the reach term), ``grasp_steps`` (int64), ``longest_grasp_run``
        (int64: the longest run of consecutive grasp steps among the scored steps),
        ``first_grasp_step`` (int64: the first step with a grasp, scored or not; -1: never),
        ``grasped_at_end`` (bool: grasped at the last step), ``held`` (bool:
        ``longest_grasp_run >= HELD_MIN_RUN_STEPS`` and ``grasped_at_end``),
        ``min_distance_m`` (the closest hand-object distance over all steps; inf for a
        diverged trial), ``final_height_m``, ``fell`` (bool), ``diverged`` (bool); plus
        ``total`` (n,), the fitness ``evaluate`` gives, bit for bit.

        With ``bounds`` (one per genome), exact early termination: a genome stops once it
        cannot reach its bound (-inf: none), and ``stopped`` (n,) bool says which did; a
        stopped genome's ``total`` is an upper bound below its bound, its trials not run
        have default outcomes; the others' are as without, bit for bit. With
        ``orders`` too ((n, n_trials) trial indices, each row a permutation), genome ``g``'s
        trials run in the order ``orders[g]``: that changes only where a genome stops, never
        the ``total`` of one not stopped nor which genomes reach their bound."""
    def evaluate_conditions(
        self, configs: Sequence[_ConfigArg], genes: npt.NDArray[Any]
    ) -> list[_TrialOutcomes]:
        """``evaluate_trials`` of the population under each of ``configs`` (configs that
        differ from this evaluator's in their scene or trials, e.g. the object's position,
        with the same network), all on this evaluator's pool in one call: one dict per
        config, in order, bit for bit what an Evaluator of that config gives."""
    def record(self, genome: npt.NDArray[Any], trial: int) -> _TrialRecord:
        """Every control step of trial ``trial`` (0-based) of one genome, uint16 genes or
        float64 parameters of shape (n_params,): ``time_s`` (T,), ``joint_angles`` (T, 27),
        ``link_poses`` (T, n_links, 7: x y z qx qy qz qw), ``object_pose`` (T, 7),
        ``sensors`` (T, 21), ``motors`` (T, 16), ``contacts`` (T, 6) uint32 (contact points
        per touch part with anything outside the robot; of them ``table_contacts`` (T, 6)
        with the table and ``object_contacts`` (T, 6) with the object), ``object_table``
        (T,) bool (the object touches the table), ``distance_m`` (T,), ``grasp`` (T,) bool;
        plus ``link_names`` as a list of str and
        ``outcome``, the trial's outcome as ``evaluate_trials`` has it (a dict of scalars:
        ``fitness``, ``grasp_steps``, ``longest_grasp_run``, ``first_grasp_step``, ``held``,
        ...)."""
    def bench(self, genes: npt.NDArray[Any], repeats: Optional[int] = None) -> dict[str, float]:
        """Evaluate ``genes`` ``repeats`` (1 to 1,000,000; None: 1) times, timed in Rust;
        returns ``seconds`` and ``control_steps`` (genomes x trials x steps x repeats)."""

def run_ceiling(config_toml: _ConfigArg) -> _OutcomeArrays:
    """Run the scripted ceiling controller on every trial of the config (at most 18).

    Returns one array per field of ``OUTCOME_FIELDS``, one entry per trial (what
    ``Evaluator.evaluate_trials`` has per genome). Raises ConfigError for a bad config or
    more trials than the ceiling table has.
    """

def record_ceiling(config_toml: _ConfigArg, trial: int) -> _TrialRecord:
    """Every control step of one trial of the scripted ceiling controller, with the keys of
    ``Evaluator.record`` (its ``motors`` are 0). Raises PrehensionError for a trial the
    table does not have."""
