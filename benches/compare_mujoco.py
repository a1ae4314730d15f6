"""prehension-rs beside the MuJoCo reference script, in one run on this machine (issue 15).

    python benches/compare_mujoco.py [--rounds 2] [--ref DIR] [--venv DIR]

Alternates `prehension-rs bench --threads 2` (random genomes, the paper's 18 trials x 400
steps) with the MuJoCo model's `bench.py --quick` (case `random_net`, 2 worker processes) and
prints both evaluations/s and their ratio, round by round. The MuJoCo script lives outside
this repository (default `../shared/ref/mujoco` beside the checkout, or `--ref`); when it is
not there the comparison is skipped with a message and exit code 0. Its own requirements are
installed once into a virtual environment outside it (`--venv`, default
`~/.cache/prehension-rs/mujoco-venv`). Nothing here is asserted: speed is measured.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _mujoco_python(ref: Path, env_dir: Path) -> Path:
    python = env_dir / "bin" / "python"
    if not python.exists():
        print(f"creating {env_dir} for the MuJoCo script's requirements", flush=True)
        venv.create(env_dir, with_pip=True)
        subprocess.run(
            [str(python), "-m", "pip", "install", "-q", "-r", str(ref / "requirements.txt")],
            check=True,
        )
    return python


def _ours() -> float:
    exe = shutil.which("prehension-rs")
    cmd = [exe] if exe else [sys.executable, "-m", "prehension_rs"]
    out = subprocess.run(
        [*cmd, "bench", "--threads", "2", "--json"], check=True, capture_output=True, text=True
    )
    return float(json.loads(out.stdout)["evaluations_per_s"])


def _mujoco(python: Path, ref: Path) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        result = Path(tmp) / "bench.json"
        subprocess.run(
            [str(python), "bench.py", "--quick", "--json", str(result)],
            cwd=ref,
            check=True,
            capture_output=True,
        )
        return float(json.loads(result.read_text())["random_net"]["evals_per_s_2proc"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=2, help="alternating rounds (default 2)")
    parser.add_argument("--ref", type=Path, default=ROOT.parent / "shared" / "ref" / "mujoco")
    parser.add_argument(
        "--venv", type=Path, default=Path.home() / ".cache" / "prehension-rs" / "mujoco-venv"
    )
    args = parser.parse_args(argv)
    if not (args.ref / "bench.py").exists():
        print(f"skipped: no MuJoCo reference script at {args.ref} (give --ref DIR)")
        return 0
    python = _mujoco_python(args.ref, args.venv)
    print(f"{'round':>5} {'prehension-rs eval/s':>21} {'MuJoCo script eval/s':>21} {'ratio':>6}")
    for r in range(1, args.rounds + 1):
        ours, theirs = _ours(), _mujoco(python, args.ref)
        print(f"{r:>5} {ours:>21.3f} {theirs:>21.3f} {ours / theirs:>6.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
