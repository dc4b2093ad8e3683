"""Does a fresh venv installed by the README's setup block hold exactly the lock's versions?

Makes a new venv, runs the README's ``ci:setup`` commands in it (its ``pip`` and ``python`` first
on PATH; the ``apt-get`` commands are left out unless ``--apt``), then diffs the venv's
``pip freeze --all`` against ``requirements-py311.lock``. torch is not in the lock (its source is
the environment's): it must be the version that pyproject.toml pins, any local label (``+cpu``)
allowed. pip itself and the editable gpnav are the only other names allowed outside the lock.
With ``--behaviour`` it then runs the behaviour guard (``tests/test_behaviour.py``) with the
venv's Python: same seeds on the locked install, the recorded digests.

Run: python benchmarks/check_lock.py [--venv /tmp/lockvenv] [--behaviour]
(downloads what the lock names that the machine does not have: a few minutes)
Exit code 0 when the install matches the lock (and the guard passes), 1 otherwise.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
import venv
from pathlib import Path

import common

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements-py311.lock"
README = ROOT / "README.md"
ALLOWED_OUTSIDE = {"pip", "gpnav"}
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)")


def normalise(name: str) -> str:
    """The PEP 503 form of a distribution name."""
    return re.sub(r"[-_.]+", "-", name).lower()


def pins(lines: list[str]) -> dict[str, str]:
    """``name==version`` lines (requirements or freeze format) as {normalised name: version}."""
    found = {}
    for line in lines:
        match = PIN.match(line.strip())
        if match:
            found[normalise(match.group(1))] = match.group(2)
    return found


def setup_commands(readme: Path, apt: bool) -> str:
    """The README's ci:setup block, as ``.ci/run`` extracts it; without ``apt-get`` steps."""
    lines = readme.read_text().splitlines()
    start = lines.index("<!-- ci:setup -->") + 2
    block = lines[
        start : start + next(i for i, s in enumerate(lines[start:]) if s.startswith("```"))
    ]
    if apt:
        return "\n".join(block)
    kept = []
    for line in block:
        steps = [s for s in line.split("&&") if not s.strip().startswith("apt-get")]
        if steps:
            kept.append("&&".join(steps).strip())
    return "\n".join(kept)


def torch_pin() -> str:
    """The version pyproject.toml pins torch to."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    spec = next(
        d for d in project["dependencies"] if normalise(re.split(r"[=<>!~ ]", d)[0]) == "torch"
    )
    return spec.split("==", 1)[1].strip()


def diff(lock: dict[str, str], frozen: dict[str, str], torch: str) -> list[str]:
    """One line per difference between the lock (plus torch) and the venv's freeze."""
    out = []
    for name in sorted(set(lock) | set(frozen)):
        want, have = lock.get(name), frozen.get(name)
        if name == "torch":
            if have is None or have.split("+")[0] != torch:
                out.append(f"torch: pyproject pins {torch}, venv has {have}")
        elif name in ALLOWED_OUTSIDE and want is None:
            continue
        elif have is None:
            out.append(f"- {name}=={want}  (in the lock, not installed)")
        elif want is None:
            out.append(f"+ {name}=={have}  (installed, not in the lock)")
        elif want != have:
            out.append(f"~ {name}: lock {want}, venv {have}")
    return out


def main() -> int:
    args = common.parser(__doc__)
    args.add_argument("--venv", type=Path, default=Path("/tmp/lockvenv"), help="made anew")
    args.add_argument("--apt", action="store_true", help="run the block's apt-get steps too")
    args.add_argument("--behaviour", action="store_true", help="then run the behaviour guard")
    opts, record = common.start(__file__, __doc__, args)

    if opts.venv.exists():
        shutil.rmtree(opts.venv)
    venv.create(opts.venv, with_pip=True)
    bindir = opts.venv / "bin"
    env = dict(
        os.environ, VIRTUAL_ENV=str(opts.venv), PATH=f"{bindir}{os.pathsep}{os.environ['PATH']}"
    )
    env.pop("PYTHONPATH", None)
    commands = setup_commands(README, opts.apt)
    print(f"+ {commands}", flush=True)
    start = time.monotonic()
    subprocess.run(["bash", "-euo", "pipefail", "-c", commands], cwd=ROOT, env=env, check=True)
    setup_s = time.monotonic() - start
    print(f"setup took {setup_s:.0f} s")

    python = str(bindir / "python")
    freeze = subprocess.run(
        [python, "-m", "pip", "freeze", "--all"],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.splitlines()
    (opts.venv / "freeze.txt").write_text("\n".join(freeze) + "\n")
    lock = pins(LOCK.read_text().splitlines())
    frozen = pins(freeze)
    editable = [line for line in freeze if line.startswith("-e ")]
    differences = diff(lock, frozen, torch_pin())
    if f"-e {ROOT}" not in editable:
        differences.append(f"gpnav is not installed editable from {ROOT}")
    check = subprocess.run([python, "-m", "pip", "check"], env=env, capture_output=True, text=True)
    print(f"pip freeze --all: {opts.venv / 'freeze.txt'}")
    print(f"lock: {len(lock)} packages; venv: {len(frozen)} pinned + {len(editable)} editable")
    print(f"torch in the venv: {frozen.get('torch')} (pyproject pins {torch_pin()})")
    print(f"pip check: {check.stdout.strip() or check.stderr.strip()}")
    print("\n".join(differences) or "pip freeze matches the lock exactly")
    failed = bool(differences) or check.returncode != 0
    guard_line = "not run (--behaviour)"
    if opts.behaviour:
        guard = [python, "-m", "pytest", "-rs", "-p", "no:cacheprovider"]
        guard.append("tests/test_behaviour.py")
        print(f"+ {' '.join(guard)}", flush=True)
        ran = subprocess.run(guard, cwd=ROOT, env=env, capture_output=True, text=True)
        guard_line = ran.stdout.strip().splitlines()[-1]
        print(guard_line)
        # the guard skips itself on another install: here a skip is a failure too
        failed |= ran.returncode != 0 or "skipped" in ran.stdout.lower()
    record.table(
        "a fresh venv installed by the README's setup block, against the lock",
        ["check", "result"],
        [
            ["setup (download and install)", f"{setup_s:.0f} s"],
            ["lock", f"{len(lock)} packages (torch pinned in pyproject.toml)"],
            ["venv", f"{len(frozen)} pinned + {len(editable)} editable (gpnav)"],
            ["torch", f"{frozen.get('torch')} (pyproject pins {torch_pin()})"],
            ["pip freeze --all against the lock", "; ".join(differences) or "identical"],
            ["pip check", check.stdout.strip() or check.stderr.strip()],
            ["behaviour guard in the venv (recorded digests)", guard_line],
        ],
    )
    record.write()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
