"""A run as one self-contained HTML file (``prehension-rs report RUN_DIR``): the table per
replication, Figure 5 with the held trials, the champion's per-trial table, an interactive
3-D view of one recorded trial, the config's differences from its preset, and provenance.

Everything is inlined (figures as ``data:`` URIs, the trace as JSON, the viewer's script),
and a Content-Security-Policy forbids the page any fetch: it works offline and from a mail
attachment. The numbers come from :mod:`prehension_rs.campaign` (the ``table`` command) and
:mod:`prehension_rs.demo` (the per-trial table); this module only lays them out.
"""

from __future__ import annotations

import base64
import html
import io
import json
import logging
import os
import platform
import subprocess
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._files import atomic_write_text
from prehension_rs._inputs import read_text
from prehension_rs._native import Config, Evaluator, __version__, model_info
from prehension_rs.config import PRESETS, ConfigSource, preset_text, trial_scene_object
from prehension_rs.errors import RunDirError
from prehension_rs.run_dir import SUMMARY_FILE

__all__ = [
    "CSP",
    "DECIMALS",
    "champion_report",
    "config_differences",
    "run_report",
    "write_report",
    "write_report_quietly",
]

_log = logging.getLogger("prehension_rs")

#: The page's Content-Security-Policy: no fetch of any kind; only its own inline script and
#: style and ``data:`` images.
CSP = (
    "default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
    "script-src 'unsafe-inline'; base-uri 'none'; form-action 'none'"
)
#: Decimals of the embedded trace (0.1 mm in positions).
DECIMALS = 4

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.2em 2em; color: #222; max-width: 1100px; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
td.text, th.text { text-align: left; }
h2 { margin-top: 1.4em; border-bottom: 1px solid #ddd; }
#viewer { border: 1px solid #999; cursor: grab; touch-action: none; }
.controls { margin: 0.4em 0; }
#scrub { width: 480px; vertical-align: middle; }
code { background: #f2f2f2; padding: 0 0.2em; }
"""


# --- the pieces -----------------------------------------------------------------------------


def _table(heads: Sequence[str], rows: Sequence[Sequence[Any]], *, cls: str = "") -> str:
    """An HTML table; a cell that is not a number is left-aligned."""

    def cell(tag: str, value: Any) -> str:
        text = str(value)
        numeric = text.replace(".", "", 1).replace("/", "", 1).lstrip("-").isdigit()
        align = "" if numeric else ' class="text"'
        return f"<{tag}{align}>{html.escape(text)}</{tag}>"

    head = "".join(cell("th", h) for h in heads)
    body = "".join("<tr>" + "".join(cell("td", v) for v in row) + "</tr>" for row in rows)
    klass = f' class="{cls}"' if cls else ""
    return f"<table{klass}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _markdown_table(text: str, cls: str) -> str:
    """A Markdown table (as :func:`prehension_rs.campaign.format_markdown` prints it) and the
    lines after it, as HTML: the same cells, nothing recomputed."""
    lines = text.splitlines()
    cells = [[c.strip() for c in line.strip().strip("|").split("|")] for line in lines[:1]]
    body = []
    rest = []
    for line in lines[2:]:
        if line.startswith("|"):
            body.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif line.strip():
            rest.append(f"<p>{html.escape(line)}</p>")
    return _table(cells[0], body, cls=cls) + "".join(rest)


def _png_uri(figure: Any) -> str:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def _fitness_figure(
    histories: Mapping[int, Mapping[str, npt.NDArray[np.float64]]], trials: int
) -> str:
    """Figure 5 (best and mean F per generation) above the held trials of each generation's
    best genome (history.csv's ``best_held_trials``), as a PNG data URI."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_f, ax_h) = plt.subplots(2, 1, figsize=(8.0, 6.0), dpi=100, sharex=True)
    cmap = plt.get_cmap("tab10")
    for i, (rep, h) in enumerate(sorted(histories.items())):
        colour = cmap(i % 10)
        gen = h["generation"]
        ax_f.plot(gen, h["best"], color=colour, linewidth=1.6, label=f"replication {rep}")
        ax_f.plot(gen, h["mean"], color=colour, linewidth=0.9, linestyle="--", alpha=0.75)
        if "best_held_trials" in h:
            ax_h.step(gen, h["best_held_trials"], where="post", color=colour, linewidth=1.4)
    ax_f.set_ylabel("fitness F (solid: best, dashed: mean)")
    ax_h.set_ylabel("trials held by the best")
    ax_h.set_xlabel("generation")
    for ax in (ax_f, ax_h):
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=0)
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax_f.set_ylim(bottom=0)
    ax_h.set_ylim(0, trials + 0.5)
    ax_h.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax_f.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    uri = _png_uri(fig)
    plt.close(fig)
    return uri


def _flatten(doc: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in doc.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def config_differences(config: ConfigSource) -> tuple[str, list[tuple[str, Any, Any]]]:
    """The preset ``config`` (resolved TOML text) is nearest to, and the keys where they
    differ as ``(key, config's value, preset's value)``, sorted by key (a key the one lacks
    shows ``-``). The nearest preset is the one with the fewest differences, the paper's on
    a tie: the run's saved config does not record which preset it started from."""
    mine = _flatten(Config(config).to_dict())
    best: Optional[tuple[str, list[tuple[str, Any, Any]]]] = None
    for name in PRESETS:
        theirs = _flatten(Config(preset_text(name)).to_dict())
        diff = [
            (key, mine.get(key, "-"), theirs.get(key, "-"))
            for key in sorted(set(mine) | set(theirs))
            if mine.get(key, "-") != theirs.get(key, "-")
        ]
        if best is None or len(diff) < len(best[1]):
            best = (name, diff)
    assert best is not None
    return best


def _git_commit() -> str:
    """The commit of the package's source tree, if it is a git checkout (best effort)."""
    here = Path(__file__).resolve().parent

    def git(*args: str) -> subprocess.CompletedProcess[str]:
        command = ["git", "-C", str(here), *args]
        return subprocess.run(command, capture_output=True, text=True, timeout=5, check=False)

    try:
        done = git("rev-parse", "--short=12", "HEAD")
        commit = done.stdout.strip()
        if done.returncode != 0 or not commit:
            return "unknown (not a git checkout)"
        dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
        return commit + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.SubprocessError, ValueError):
        return "unknown (no git)"


def _saved_command(run_dir: Path) -> Optional[str]:
    """The command line saved in the run's files, if any (``summary.json``'s ``command``);
    None if it is not there or not a summary ``evolve`` wrote (a FIFO, a huge or deeply
    nested file: it is read as every input is, bounded and never blocking)."""
    try:
        text = read_text(run_dir / SUMMARY_FILE, what="summary", error=RunDirError)
        summary = json.loads(text)
    except (OSError, ValueError, RecursionError, RunDirError):
        return None
    command = summary.get("command") if isinstance(summary, dict) else None
    if isinstance(command, list):
        return " ".join(str(c) for c in command)
    return str(command) if isinstance(command, str) else None


def _provenance(command: Optional[str], wall: Sequence[tuple[str, Optional[float]]]) -> str:
    rows: list[tuple[str, Any]] = [
        ("prehension-rs version", __version__),
        ("git commit", _git_commit()),
        ("command line", command or "unknown (not saved in the run's files)"),
    ]
    for what, seconds in wall:
        text = "unknown" if seconds is None else f"{seconds:.0f} s ({seconds / 3600:.2f} h)"
        rows.append((f"wall time, {what}", text))
    rows += [
        ("machine", f"{platform.platform()}, {platform.machine()}, {os.cpu_count()} CPUs"),
        ("Python", platform.python_version()),
    ]
    return _table(["what", "value"], rows, cls="provenance")


# --- the viewer ---------------------------------------------------------------------------


def _rounded(shape: Mapping[str, Any]) -> dict[str, Any]:
    """A shape dict with its points and sizes rounded to the micrometre, for the page."""
    return {
        k: [round(float(x), 6) for x in v] if isinstance(v, list) else v for k, v in shape.items()
    }


def trace_json(config: ConfigSource, record: Mapping[str, Any], trial: int, title: str) -> str:
    """The viewer's data for one recorded trial (``Evaluator.record``) as JSON: times, link
    and object poses per step rounded to :data:`DECIMALS`, the links' real collider shapes,
    the trial's object and the table, the grasp per step and a view that frames them."""
    # The shapes as data have one home, beside the meshes the glTF export makes of them; the
    # viz package is imported here, when it is needed, as it brings matplotlib along.
    from prehension_rs.viz._mesh import body_frame, object_shapes

    info = model_info(config)
    scene = info["scene"]
    names = [str(n) for n in record["link_names"]]
    by_name = {link["name"]: link for link in info["links"]}
    links = []
    for name in names:
        link = by_name[name]
        shapes = [_rounded(body_frame(s, link["anchor_m"])) for s in link["shapes"]]
        links.append({"name": name, "hand": bool(link["in_hand"]), "shapes": shapes})
    poses = np.round(np.asarray(record["link_poses"], dtype=np.float64), DECIMALS)
    objects = np.round(np.asarray(record["object_pose"], dtype=np.float64), DECIMALS)
    time_s = np.asarray(record["time_s"], dtype=np.float64)
    hx, hy = (float(v) for v in scene["table_half_extents_m"])
    cx, cy = (float(v) for v in scene["table_centre_xy_m"])
    half_z = float(scene["table_half_thickness_m"])
    top = float(scene["table_top_z_m"])
    table = {"kind": "cuboid", "centre_m": [cx, cy, top - half_z], "half_m": [hx, hy, half_z]}
    points = np.concatenate([poses[..., :3].reshape(-1, 3), objects[:, :3]])
    lo, hi = points.min(axis=0), points.max(axis=0)
    obj = trial_scene_object(scene, trial)
    data = {
        "title": title,
        "trial": trial,
        "time_s": np.round(time_s, DECIMALS).tolist(),
        "frame_dt_s": float(time_s[1] - time_s[0]) if time_s.size > 1 else 0.01,
        "links": links,
        "link_poses": poses.reshape(poses.shape[0], -1).tolist(),
        "object": {
            "name": obj["name"],
            "shapes": [_rounded(o) for o in object_shapes(obj["shape"], obj["size_m"])],
        },
        "object_pose": objects.tolist(),
        "table": table,
        "grasped": [int(g) for g in np.asarray(record["grasp"], dtype=bool)],
        # Between the middle of everything that moves and the object, where the hand goes.
        "view_centre_m": np.round((lo + hi) / 4 + objects[0, :3] / 2, DECIMALS).tolist(),
        "view_span_m": round(1.15 * float(np.max(hi - lo)) + 0.05, DECIMALS),
    }
    # "</" would end the <script> element that holds the JSON.
    return json.dumps(data, separators=(",", ":")).replace("</", "<\\/")


def _viewer(trace: str, title: str) -> str:
    script = resources.files("prehension_rs").joinpath("report_viewer.js").read_text("utf-8")
    size_kb = len(trace.encode("utf-8")) / 1024
    return (
        f"<h2>The trial, in 3-D</h2><p>{html.escape(title)}. Drag to rotate, scroll to "
        "zoom; the slider scrubs. The links' collider shapes and the object as the simulation "
        f"builds them, posed at every control step (the embedded trace: {size_kb:.0f} KB).</p>"
        '<canvas id="viewer" width="640" height="480"></canvas>'
        '<div class="controls"><button id="play" type="button">play</button> '
        '<input id="scrub" type="range" min="0" max="0" value="0"> '
        '<span id="frame-label"></span></div>'
        f'<script id="trace" type="application/json">{trace}</script>'
        f"<script>{script}</script>"
    )


# --- the page -----------------------------------------------------------------------------


def _page(title: str, sections: Sequence[str]) -> str:
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta http-equiv="Content-Security-Policy" content="{CSP}">'
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>"
        f"<h1>{html.escape(title)}</h1>" + "".join(sections) + "</body></html>\n"
    )


def _pick_trial(rows: Sequence[Mapping[str, Any]], trial: Optional[int]) -> int:
    """``trial`` if given (checked), else the held trial with the highest F, else the trial
    with the highest F."""
    from prehension_rs.errors import RunDirError

    if trial is None:
        ranked = sorted(rows, key=lambda r: (r["held"] == "yes", float(r["trial_f"])))
        return int(ranked[-1]["trial"])
    if not 0 <= trial < len(rows):
        raise RunDirError(f"--trial {trial} is out of range: allowed 0..{len(rows) - 1}")
    return trial


def _champion_sections(
    config: ConfigSource,
    genome: npt.NDArray[np.uint16],
    label: str,
    trial: Optional[int],
    threads: Optional[int],
    rows: Optional[list[dict[str, Any]]] = None,
) -> list[str]:
    """The per-trial table of ``genome`` (``rows`` of :func:`~prehension_rs.demo.trial_table`
    if already computed) and the 3-D view of one of its trials."""
    from prehension_rs.demo import TRIAL_COLUMNS, trial_table

    if rows is None:
        rows = trial_table(config, genome, threads)
    chosen = _pick_trial(rows, trial)
    held = sum(r["held"] == "yes" for r in rows)
    table = _table(
        [head for _, head in TRIAL_COLUMNS],
        [[r[key] for key, _ in TRIAL_COLUMNS] for r in rows],
        cls="trials",
    )
    record = Evaluator(config, threads).record(genome, chosen)
    row = rows[chosen]
    title = (
        f"{label}, trial {chosen} ({row['object']}): F of trial {row['trial_f']} of 1, "
        f"first grasp at step {row['first_grasp_step']}, held {row['held']}"
    )
    return [
        f"<h2>The champion's trials</h2><p>{html.escape(label)}: held in {held} of "
        f"{len(rows)} trials (first grasp step -1: never).</p>{table}",
        _viewer(trace_json(config, record, chosen, title), title),
    ]


def _config_section(config: ConfigSource) -> str:
    preset, diff = config_differences(config)
    if not diff:
        return f"<h2>Config</h2><p>Identical to the <code>{preset}</code> preset.</p>"
    rows = [(key, json.dumps(mine), json.dumps(theirs)) for key, mine, theirs in diff]
    return (
        f"<h2>Config</h2><p>Its differences from the <code>{preset}</code> preset (the "
        f"nearest one): {len(diff)} keys.</p>"
        + _table(["key", "this run", f"preset {preset}"], rows, cls="config")
    )


def run_report(
    run_dir: Union[str, os.PathLike[str]],
    *,
    replication: Optional[int] = None,
    trial: Optional[int] = None,
    threads: Optional[int] = None,
    command: Optional[str] = None,
    overrides: Sequence[str] = (),
) -> str:
    """The report of a run directory as HTML text. ``replication`` is the champion's
    replication (default: the best one), ``trial`` the trial shown in 3-D (default: the
    champion's best), ``command`` the command line if the run's files do not hold one,
    ``overrides`` (``section.key=value``) keys set over the run's config for the
    re-evaluations, as ``table --set`` does.
    RunDirError for a missing or incomplete run directory or a bad replication or trial."""
    from prehension_rs.campaign import (
        format_behaviour_markdown,
        format_markdown,
        replication_table,
    )
    from prehension_rs.errors import RunDirError
    from prehension_rs.run_dir import best_replication, open_run

    run = open_run(run_dir, overrides)
    rows = replication_table(run, threads)
    if not rows:
        raise RunDirError(f"{os.fspath(run_dir)!r} has no replication with a generation yet")
    rep = best_replication(run) if replication is None else replication
    done = [r["replication"] for r in rows]
    if rep not in done:
        have = ", ".join(str(r) for r in done)
        raise RunDirError(f"--replication {rep} has no generation yet; allowed: {have}")
    histories = {r: run.history(r) for r in done}
    name = Path(run_dir).resolve().name
    figure = _fitness_figure(histories, run.n_trials)
    sections = [
        "<h2>Replications</h2>" + _markdown_table(format_markdown(rows), "replications"),
        "<h2>Behaviour in the held trials</h2>"
        + _markdown_table(format_behaviour_markdown(rows), "behaviour"),
        f'<h2>Figure 5</h2><img alt="fitness per generation" src="{figure}">',
        *_champion_sections(
            run.config, run.champion(rep)[1], f"replication {rep}'s best genome", trial, threads
        ),
        _config_section(run.config),
    ]
    wall = [
        (f"replication {r['replication']}", None if r["wall_h"] is None else 3600 * r["wall_h"])
        for r in rows
    ]
    command = _saved_command(Path(run_dir)) or command
    sections.append("<h2>Provenance</h2>" + _provenance(command, wall))
    return _page(f"prehension-rs report: {name}", sections)


def champion_report(
    *,
    trial: Optional[int] = None,
    threads: Optional[int] = None,
    command: Optional[str] = None,
    rows: Optional[list[dict[str, Any]]] = None,
) -> str:
    """The report of the champion shipped with the package (``prehension-rs demo``): its
    per-trial table (``rows`` if the caller has them), the 3-D view of a trial, its config
    against the presets, provenance. The champion ships without its run's history, so there
    is no Figure 5 here."""
    from prehension_rs.demo import champion

    best = champion()
    sections = [
        "<p>The champion shipped with the package: the best genome of the project's campaign "
        "(results/paper, replication 0), evaluated now from its genes. Its run's history and "
        "Figure 5 are in that run directory (<code>prehension-rs report results/paper</code>)."
        "</p>",
        *_champion_sections(best.config, best.genome, "the champion", trial, threads, rows),
        _config_section(best.config),
        "<h2>Provenance</h2>"
        + _provenance(command, [("evolution (not shipped with the champion)", None)]),
    ]
    return _page("prehension-rs report: the shipped champion", sections)


def write_report(path: Union[str, os.PathLike[str]], text: str) -> Path:
    """Write a report's HTML atomically; returns the path."""
    out = Path(path)
    atomic_write_text(out, text)
    return out


def write_report_quietly(
    folder: Union[str, os.PathLike[str]], build: Callable[[], str]
) -> Optional[Path]:
    """``folder/report.html`` from ``build()`` (:func:`run_report` or
    :func:`champion_report`) at the end of a command; any failure is one warning line, never
    an exception: the command's results are saved already and must stay its outcome."""
    try:
        return write_report(Path(folder) / "report.html", build())
    except Exception as exc:
        _log.warning("warning: no report written (%s)", " ".join(str(exc).split()))
        return None
