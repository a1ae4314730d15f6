"""The arm's speed envelope (issue 22, item 4): the hand's peak speed under maximal muscle
commands, from every starting posture of the protocol.

    python benches/speed_envelope.py [--config results/paper/config.toml]
        [--set SECTION.KEY=VALUE ...] [--steps 100] [--patterns all|single]
        [--random N] [--seed 1] [--calibration [--hand-speed 2.7]] [--csv FILE.csv]

What it measures. A "maximal" command saturates the network's motor outputs. The arm
motor neurons have no bias (SPEC.md section 5: only the internal and hand motor neurons
do), so the genome built here makes the internal neurons a constant bias: their biases
are at the top of the weight range (+10, output logistic(0.5 * 10) = 0.993), every
``internal -> arm_motors`` weight is +10 or -10, every other weight is 0. Each arm motor
then sees a net input of about +-49.7 and sits at 1 or 0 (to within 1e-21) from the first
step. A command pattern picks, for each of the 7 arm joints A..G, which of its two
muscles is fully active and which silent: ``L`` = the agonist (it pulls the joint towards
the low end of its range), ``H`` = the antagonist (towards the high end). ``--patterns
all`` (the default) runs the 2^7 = 128 combinations, ``single`` the 14 patterns that drive
one joint and leave the other six pairs silent (both muscles at 0: passive forces only),
``none`` no pattern (with ``--calibration`` or ``--random``).
The hand motors' biases are -10 and their time constants 1: the hand stays open (theta =
0) throughout. The genome is checked against the recorded motor outputs.

Each pattern runs from each of the config's starting postures (18) for ``--steps``
control steps with the trial's object on the table, through ``Evaluator.record`` (the
native core steps the physics; Python only reads the trace). The hand's speed is that of
the mean position of the hand's link origins (wrist abduction link onwards; this study's
own measure, a point nearer the fingers than the palm link origin whose speed ``behaviour``
and the replay's time series give), differentiated with ``numpy.gradient`` over the
recorded steps.
The hand's first touch is the first step after the first recorded one at which any touch
sensor counts a contact (the sensors count contacts with the world outside the robot:
table, torso, object).

Printed: per posture, the largest peak speed over the patterns (with its time and
pattern), the median over patterns of the peak and of its time, and the fraction of
patterns whose peak comes before the hand's first touch.

``--random N`` also runs N genomes of uniformly random genes (the GA's initial
population) on the 18 trials and prints each one's peak hand speed and its time per
trial (median and largest over the trials), how many trials touch anything, and the speed
at which the hand arrives at its first touch as a fraction of its peak speed before that
touch (median over the touching trials; below 0.3 counts as decelerated, issue 22's
criterion).

``--calibration`` prints per arm joint the peak muscle-pair torque (eq. 1 at full
activation x ``arm.torque_scale_nm``), the damping that eq. 1's viscous term and
``arm.joint_damping_nms`` give, the inertia of the chain beyond the joint about its axis
with the arm hanging straight (the zero posture, from the model's shapes at one density;
Monte Carlo, 20000 points per shape), and what follows: the angular acceleration at rest,
the damping time constant, the damping-limited joint speed, and the hand speed that speed
gives at the hand's distance from the axis. Then the joint damping c_j = tau_pk_j / omega0
that caps the extended arm's hand at ``--hand-speed`` m/s (default 2.7), as a ``--set``
override.

Nothing is written except the optional ``--csv`` (the per-pattern, per-posture rows).
Run with the installed package, e.g.
``nice -n 10 python benches/speed_envelope.py``.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import sys
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from prehension_rs import Evaluator
from prehension_rs._native import hill_muscle_force, model_info
from prehension_rs.config import load_config

ARM = "ABCDEFG"
N_ARM_MOTORS = 14
GROUP_SIZES = {
    "vision": 3,
    "arm_proprio": 7,
    "hand_proprio": 5,
    "touch": 6,
    "arm_motors": 14,
    "hand_motors": 2,
}


def layout(doc: dict[str, Any]) -> dict[str, Any]:
    """Offsets of the parameter vector (network.rs, "Parameter order"): each block's weight
    offset and shape, then the biases and the time constants."""
    net = doc["network"]
    n_int = int(net["internal"])
    sizes = dict(GROUP_SIZES, internal=n_int)
    blocks: dict[tuple[str, str], tuple[int, int, int]] = {}
    at = 0
    for blk in net["blocks"]:
        src, dst = blk["from"], blk["to"]
        if src == dst == "internal" and not net["recurrent"]:
            continue
        blocks[(src, dst)] = (at, sizes[dst], sizes[src])
        at += sizes[dst] * sizes[src]
    return {
        "blocks": blocks,
        "n_internal": n_int,
        "bias_internal": at,
        "bias_hand": at + n_int,
        "tau_touch": at + n_int + 2,
        "tau_hand": at + n_int + 8,
        "n_params": at + n_int + 10,
    }


def command_genome(lay: dict[str, Any], motors: npt.NDArray[np.float64], wmax: float) -> Any:
    """Real-valued parameters whose arm motors output ``motors`` (14 values, each 0 or 1)
    from the first step on, the hand held open."""
    if ("internal", "arm_motors") not in lay["blocks"]:
        raise SystemExit("the topology has no internal -> arm_motors block to drive the arm")
    p = np.zeros(lay["n_params"])
    n_int = lay["n_internal"]
    p[lay["bias_internal"] : lay["bias_internal"] + n_int] = wmax
    off, n_to, n_from = lay["blocks"][("internal", "arm_motors")]
    w = np.where(motors > 0.5, wmax, -wmax)
    p[off : off + n_to * n_from] = np.repeat(w, n_from)
    p[lay["bias_hand"] : lay["bias_hand"] + 2] = -wmax
    p[lay["tau_hand"] : lay["tau_hand"] + 2] = 1.0
    return p


def patterns(kind: str) -> list[tuple[str, npt.NDArray[np.float64]]]:
    """(name, 14 motor values): every L/H combination of the 7 joints, or one joint at a
    time (``.`` = both muscles silent)."""
    out = []
    if kind == "all":
        for combo in itertools.product("LH", repeat=7):
            m = np.zeros(N_ARM_MOTORS)
            for j, c in enumerate(combo):
                m[2 * j + (0 if c == "L" else 1)] = 1.0
            out.append(("".join(combo), m))
    else:
        for j in range(7):
            for c in "LH":
                m = np.zeros(N_ARM_MOTORS)
                m[2 * j + (0 if c == "L" else 1)] = 1.0
                out.append(("." * j + c + "." * (6 - j), m))
    return out


def hand_path(rec: dict[str, Any]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(time s, hand position m) of a trace: the mean of the hand's link origins."""
    names = list(rec["link_names"])
    first = names.index("wrist_abduction")
    t = np.asarray(rec["time_s"])
    return t, np.asarray(rec["link_poses"])[:, first:, :3].mean(axis=1)


def peak(rec: dict[str, Any]) -> tuple[float, float, bool, float]:
    """Peak hand speed (central differences), its time, whether it comes before the hand's
    first touch, and the speed at which the hand arrives at that touch as a fraction of the
    peak speed before the touch, the reach's peak (nan: no touch, or one within the first
    two steps). The arrival speed is that of the last step wholly before the touch (step
    i - 1 to i - 2 when the touch is first recorded at step i: the step that ends in contact
    already holds the impact)."""
    t, hand = hand_path(rec)
    v = np.linalg.norm(np.gradient(hand, t, axis=0), axis=1)
    k = int(np.argmax(v))
    # The first recorded step is left out: a starting posture may touch at its first step
    # (posture 9's palm does, for one step), before any command has moved the arm.
    touched = np.flatnonzero(np.asarray(rec["contacts"])[1:].sum(axis=1) > 0) + 1
    ratio = float("nan")
    if touched.size and touched[0] > 1:
        i = touched[0]
        arrive = np.linalg.norm(hand[i - 1] - hand[i - 2]) / (t[i - 1] - t[i - 2])
        ratio = float(arrive / max(v[:i].max(), arrive))
    return float(v[k]), float(t[k]), bool(touched.size == 0 or k < touched[0]), ratio


def envelope(ev: Evaluator, doc: dict[str, Any], kind: str) -> list[dict[str, Any]]:
    """One row per (pattern, posture)."""
    lay = layout(doc)
    if lay["n_params"] != ev.n_params:
        raise SystemExit(f"layout gives {lay['n_params']} parameters, the core {ev.n_params}")
    wmax = float(doc["network"]["weight_range"])
    rows = []
    for name, motors in patterns(kind):
        genome = command_genome(lay, motors, wmax)
        for trial in range(ev.n_trials):
            rec = ev.record(genome, trial)
            got = np.asarray(rec["motors"])[:, :N_ARM_MOTORS]
            if np.abs(got - motors).max() > 1e-6:
                raise SystemExit(f"pattern {name}: the arm motors are not saturated")
            v, tv, before, _ = peak(rec)
            rows.append(
                {
                    "pattern": name,
                    "posture": trial,
                    "peak_m_s": v,
                    "t_peak_s": tv,
                    "before_touch": before,
                }
            )
    return rows


def print_envelope(rows: list[dict[str, Any]], postures: list[list[float]]) -> None:
    n_pat = len({r["pattern"] for r in rows})
    print(f"Peak hand speed under maximal commands ({n_pat} patterns per posture)")
    print(
        f"{'post':>4} {'A,B,D,E (deg)':>16} {'max m/s':>8} {'at s':>5} {'pattern':>8} "
        f"{'median':>7} {'med t':>6} {'pre-touch':>9}"
    )
    allv = []
    for i, q in enumerate(postures):
        mine = [r for r in rows if r["posture"] == i]
        best = max(mine, key=lambda r: r["peak_m_s"])
        v = np.array([r["peak_m_s"] for r in mine])
        tv = np.array([r["t_peak_s"] for r in mine])
        pre = np.mean([r["before_touch"] for r in mine])
        allv.append(v)
        pose = f"{q[0]:.0f},{q[1]:.0f},{q[3]:.0f},{q[4]:.0f}"
        print(
            f"{i:>4} {pose:>16} {best['peak_m_s']:>8.2f} {best['t_peak_s']:>5.2f} "
            f"{best['pattern']:>8} {np.median(v):>7.2f} {np.median(tv):>6.2f} {pre:>9.2f}"
        )
    every = np.concatenate(allv)
    tall = np.array([r["t_peak_s"] for r in rows])
    print(
        f"all: peak speed median {np.median(every):.2f}, range {every.min():.2f}-"
        f"{every.max():.2f} m/s; time of peak median {np.median(tall):.2f} s; "
        f"{np.mean([r['before_touch'] for r in rows]):.2f} of peaks before the first touch"
    )


def random_reach(ev: Evaluator, n: int, seed: int) -> None:
    """Peak hand speed of ``n`` random genomes (uniform genes), per trial."""
    rng = np.random.default_rng(seed)
    genes = rng.integers(0, 65536, size=(n, ev.n_params), dtype=np.uint16)
    print(f"\nRandom genomes (uniform genes, seed {seed}): peak hand speed over the 18 trials")
    print(
        f"{'genome':>6} {'median m/s':>10} {'max m/s':>8} {'median t s':>10} {'pre-touch':>9} "
        f"{'touched':>7} {'v_touch/v_pk':>12} {'<0.3':>4}"
    )
    med = []
    for g in range(n):
        out = [peak(ev.record(genes[g], trial)) for trial in range(ev.n_trials)]
        v = np.array([o[0] for o in out])
        tv = np.array([o[1] for o in out])
        ratio = np.array([o[3] for o in out])
        hit = ratio[np.isfinite(ratio)]
        med.append(np.median(v))
        print(
            f"{g:>6} {np.median(v):>10.2f} {v.max():>8.2f} {np.median(tv):>10.2f} "
            f"{np.mean([o[2] for o in out]):>9.2f} {hit.size:>7} "
            f"{(np.median(hit) if hit.size else float('nan')):>12.2f} {(hit < 0.3).sum():>4}"
        )
    print(
        f"median over genomes of the per-genome median: {np.median(med):.2f} m/s "
        "(v_touch/v_pk: median over the trials in which the hand touched anything; <0.3: "
        "trials decelerated before the touch)"
    )


def _shape_points(s: dict[str, Any], rng: np.random.Generator, n: int) -> tuple[Any, float]:
    """``n`` points uniform in one collider shape (zero posture, world frame), its volume."""

    def in_box(half: npt.NDArray[np.float64], inside: Any) -> npt.NDArray[np.float64]:
        pts = np.empty((0, 3))
        while len(pts) < n:
            u = rng.uniform(-1.0, 1.0, size=(4 * n, 3)) * half
            pts = np.vstack([pts, u[inside(u)]])
        return pts[:n]

    kind = s["kind"]
    if kind == "ball":
        r = s["radius_m"]
        pts = in_box(np.full(3, r), lambda u: (u**2).sum(1) <= r * r) + s["centre_m"]
        return pts, 4.0 / 3.0 * np.pi * r**3
    if kind == "ellipsoid":
        rad = np.asarray(s["radii_m"])
        pts = in_box(rad, lambda u: ((u / rad) ** 2).sum(1) <= 1.0) + s["centre_m"]
        return pts, 4.0 / 3.0 * np.pi * rad.prod()
    if kind == "cuboid":
        half = np.asarray(s["half_m"])
        u = in_box(half, lambda u: np.ones(len(u), bool))
        c, sn = np.cos(s.get("rot_y_rad", 0.0)), np.sin(s.get("rot_y_rad", 0.0))
        rot = np.array([[c, 0.0, sn], [0.0, 1.0, 0.0], [-sn, 0.0, c]])
        return u @ rot.T + s["centre_m"], 8.0 * half.prod()
    if kind == "capsule":
        a, b, r = np.asarray(s["a_m"]), np.asarray(s["b_m"]), s["radius_m"]
        length = np.linalg.norm(b - a)
        mid, axis = (a + b) / 2.0, (b - a) / length
        # Sampled with its axis along z, then turned onto a -> b (the arm's capsules lie
        # along z at the zero posture; others are not handled).
        if abs(abs(axis[2]) - 1.0) > 1e-9:
            raise SystemExit("capsule not along z")
        half = np.array([r, r, length / 2.0 + r])

        def inside(u: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
            z = np.clip(u[:, 2], -length / 2.0, length / 2.0)
            return (u[:, 0] ** 2 + u[:, 1] ** 2 + (u[:, 2] - z) ** 2) <= r * r

        return in_box(half, inside) + mid, np.pi * r * r * length + 4.0 / 3.0 * np.pi * r**3
    raise SystemExit(f"unknown shape {kind}")


def _mass_points(
    links: list[Any], mass: dict[str, float]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int_]]:
    """The arm's mass as Monte Carlo points (20000 per shape, zero posture): their
    positions, their masses (each link's mass spread by volume over its shapes) and the
    index of the link that owns each."""
    rng = np.random.default_rng(0)
    pts, w = [], []
    for link in links:
        shapes = [_shape_points(s, rng, 20000) for s in link["shapes"]]
        vol = sum(v for _, v in shapes)
        for p, v in shapes:
            pts.append(p)
            w.append(np.full(len(p), mass.get(link["name"], 0.0) * v / vol / len(p)))
    owner = np.concatenate(
        [np.full(20000 * len(link["shapes"]), i) for i, link in enumerate(links)]
    )
    return np.vstack(pts), np.concatenate(w), owner


def _joint_calibration(
    j: int,
    resolved: Any,
    doc: dict[str, Any],
    links: list[Any],
    points: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int_]],
    hand_at: npt.NDArray[np.float64],
) -> dict[str, float]:
    """Arm joint ``j``: its muscle pair's peak torque, the damping of eq. 1 as written and as
    simulated, its joint damping, the inertia beyond it about its axis (``points`` of
    :func:`_mass_points`) and the hand's lever about that axis."""
    pts_all, w_all, owner = points
    mus, arm = doc["muscle"], doc["arm"]
    span = mus["max_length"] - mus["min_length"]
    q = np.linspace(0.0, 1.0, 2001)
    lo, hi = np.radians(doc["body"]["arm_ranges_deg"][j])
    t_max, scale = mus["t_max"][j], arm["torque_scale_nm"][j]
    x_ag = mus["min_length"] + span * q
    x_ant = mus["max_length"] - span * q
    tau = [
        (
            hill_muscle_force(a_ant, x_ant, 0.0, t_max, resolved)
            - hill_muscle_force(a_ag, x_ag, 0.0, t_max, resolved)
        )
        * scale
        for a_ag, a_ant in ((1.0, 0.0), (0.0, 1.0))
    ]
    dxdq = span / (hi - lo)
    anchor = np.asarray(links[j]["anchor_m"])
    axis = np.asarray(links[j]["axis"])
    rel = pts_all[owner >= j] - anchor
    perp = rel - np.outer(rel @ axis, axis)
    h = hand_at - anchor
    return {
        "t_max": t_max,
        "scale": scale,
        "tau_pk": max(np.abs(tau[0]).max(), np.abs(tau[1]).max()),
        # eq. 1 as written: T_V = b dx/dt on each muscle, torque = force x scale, so
        # d tau / d qdot = 2 b (dx/dq) scale; the implicit drive (actuate.rs,
        # muscle_linearisation) uses 2 b (dx/dq)^2 scale.
        "c_eq1": 2.0 * mus["viscosity"] * dxdq * scale,
        "c_sim": 2.0 * mus["viscosity"] * dxdq * dxdq * scale,
        "c_joint": arm["joint_damping_nms"][j],
        "inertia": float((w_all[owner >= j] * (perp**2).sum(1)).sum()),
        "lever": float(np.linalg.norm(h - (h @ axis) * axis)),
    }


def calibration(resolved: Any, doc: dict[str, Any], hand_speed_m_s: float) -> None:
    """Per arm joint: peak torque, damping, inertia beyond the joint, and what follows; then
    the joint damping that caps the extended arm's hand at ``hand_speed_m_s``."""
    info = model_info(resolved)
    links = info["links"]
    points = _mass_points(links, {s["name"]: s["mass_kg"] for s in info["segments"]})
    hand_first = [link["name"] for link in links].index("wrist_abduction")
    hand_at = np.mean([link["anchor_m"] for link in links[hand_first:]], axis=0)

    print("\nCalibration per arm joint (zero posture: arm hanging straight, hand open)")
    print(
        f"{'joint':>5} {'T_max':>6} {'scale':>6} {'tau_pk':>7} {'c_eq1':>8} {'c_sim':>8} "
        f"{'c_joint':>7} {'I kg m2':>9} {'tau/I':>7} {'I/c':>6} {'tau/c':>7} {'lever':>6} "
        f"{'v_hand':>7}"
    )
    print(
        f"{'':>5} {'':>6} {'N·m/u':>6} {'N·m':>7} {'N·m·s':>8} {'N·m·s':>8} {'N·m·s':>7} "
        f"{'':>9} {'rad/s2':>7} {'s':>6} {'rad/s':>7} {'m':>6} {'m/s':>7}"
    )
    joints = [_joint_calibration(j, resolved, doc, links, points, hand_at) for j in range(7)]
    for name, k in zip(ARM, joints):
        c, tau_pk, inertia = k["c_sim"] + k["c_joint"], k["tau_pk"], k["inertia"]
        print(
            f"{name:>5} {k['t_max']:>6.0f} {k['scale']:>6.3f} {tau_pk:>7.2f} "
            f"{k['c_eq1']:>8.5f} {k['c_sim']:>8.5f} {k['c_joint']:>7.3g} {inertia:>9.2e} "
            f"{tau_pk / inertia:>7.0f} {inertia / c:>6.2g} {tau_pk / c:>7.1f} "
            f"{k['lever']:>6.3f} {tau_pk / c * k['lever']:>7.2f}"
        )
    print(
        "tau_pk: largest |net torque| of the pair, one muscle at a = 1, the other at 0, over "
        "the range;\nc_eq1 = 2 b (dx/dq) scale: eq. 1's T_V on both muscles as written; "
        "c_sim = 2 b (dx/dq)^2 scale:\nthe damping the implicit muscle drive applies; "
        "c = c_sim + c_joint; I/c: time constant;\ntau/c: the speed at which damping "
        "balances tau_pk; v_hand = tau/c x lever (hand's distance from\nthe axis)."
    )
    lever_b = joints[1]["lever"]
    omega0 = hand_speed_m_s / lever_b
    damping = ", ".join(f"{k['tau_pk'] / omega0:.2g}" for k in joints)
    print(
        f"\nJoint damping c_j = tau_pk_j / omega0 that caps the extended arm's hand at "
        f"{hand_speed_m_s} m/s\n(omega0 = {hand_speed_m_s} / {lever_b:.3f} = {omega0:.2f} "
        f"rad/s, the same for every joint):\n  --set arm.joint_damping_nms=[{damping}]"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="results/paper/config.toml")
    ap.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE"
    )
    ap.add_argument("--steps", type=int, default=100, help="control steps per run (100: 1 s)")
    ap.add_argument("--patterns", choices=("all", "single", "none"), default="all")
    ap.add_argument("--random", type=int, default=0, metavar="N")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--calibration", action="store_true")
    ap.add_argument(
        "--hand-speed",
        type=float,
        default=2.7,
        help="hand speed (m/s) that --calibration's proposed damping caps",
    )
    ap.add_argument("--csv", metavar="FILE.csv")
    args = ap.parse_args(argv)

    overrides = list(args.overrides)
    steps = [
        "trials.steps=" + str(args.steps),
        "trials.score_from_step=" + str(min(args.steps - 1, 200)),
    ]
    resolved = load_config("paper", Path(args.config), overrides + steps)
    doc = resolved.to_dict()
    print(f"config {args.config}" + "".join(f" --set {o}" for o in overrides))
    print(f"{args.steps} control steps of {doc['physics']['control_dt_s']} s per run")
    ev = Evaluator(resolved, threads=1)
    if args.calibration:
        calibration(resolved, doc, args.hand_speed)
    if args.patterns != "none":
        rows = envelope(ev, doc, args.patterns)
        print()
        print_envelope(rows, doc["trials"]["postures_deg"])
        if args.csv:
            with open(args.csv, "w", newline="") as fh:
                wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
                wr.writeheader()
                wr.writerows(rows)
    if args.random:
        random_reach(ev, args.random, args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
