"""``make wheel-test``: build the sdist and the wheel, install the wheel into a fresh venv outside
the checkout and use it there.

1. ``python -m build`` in a temporary copy of the working tree's files (tracked, and untracked but
   not ignored): an sdist, and a wheel built from it;
2. the wheel holds every file of ``rc_envs/`` and ``rc_agents/`` and nothing else but its
   ``.dist-info``; the sdist holds the same files;
3. a fresh venv in a temporary folder gets the CPU torch (``--torch``, as the Makefile installs it)
   and then the wheel with its ``[agents,highway]`` extras;
4. that venv's python, in a temporary working directory, runs this file with ``--installed``: it
   imports the packages from the venv (at the wheel's version, which both packages read from the
   metadata pyproject.toml gives), makes and steps one env of every family, runs
   ``python -m rc_agents.rc_td3 --help`` and ``python -m rc_agents.rc_sac --help``, and trains
   the single-file agents of ``standalone/`` (copied there, as a researcher would) for 600 steps.
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rc_envs", "rc_agents")
FAMILIES = {
    "rc_envs/finger-spin-v0": "dmc",
    "rc_envs/MobileRobot-v0": "robot",
    "rc_envs/PushT-v0": "pusht",
    "rc_envs/highway-v0": "highway",
    "rc_envs/racetrack-v0": "highway",
}
STANDALONE = ("rc_td3.py", "rc_sac.py")


def run(*cmd: str | Path, cwd: Path | None = None) -> str:
    """Run ``cmd``, echoed with its wall time; its stdout. Fails with its output when it fails."""
    t0 = time.perf_counter()
    done = subprocess.run(list(map(str, cmd)), cwd=cwd, capture_output=True, text=True)
    print(f"+ {shlex.join(map(str, cmd))}  ({time.perf_counter() - t0:.0f} s)", flush=True)
    if done.returncode != 0:
        sys.exit(
            f"{shlex.join(map(str, cmd))} failed ({done.returncode}):\n{done.stdout}{done.stderr}"
        )
    return done.stdout


def source_files() -> list[str]:
    """The working tree's files that a clone of it would hold, relative to the root."""
    out = run("git", "-C", ROOT, "ls-files", "-z", "--cached", "--others", "--exclude-standard")
    return sorted(f for f in out.split("\0") if f and (ROOT / f).is_file())


def package_files(names: list[str]) -> set[str]:
    return {n for n in names if n.split("/")[0] in PACKAGES and "__pycache__" not in n}


def check_contents(wheel: Path, sdist: Path, expected: set[str], version: str) -> None:
    """The wheel holds ``expected`` and its metadata; the sdist holds ``expected``."""
    info = f"reward_curriculum-{version}.dist-info/"
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    missing, extra = expected - names, {n for n in names - expected if not n.startswith(info)}
    if missing or extra:
        sys.exit(f"{wheel.name}: missing {sorted(missing)}, unexpected {sorted(extra)}")
    with tarfile.open(sdist) as t:
        prefix = f"reward_curriculum-{version}/"
        in_sdist = {m.name.removeprefix(prefix) for m in t.getmembers() if m.isfile()}
    if expected - in_sdist:
        sys.exit(f"{sdist.name}: missing {sorted(expected - in_sdist)}")
    print(f"{wheel.name}: the {len(expected)} files of {' and '.join(PACKAGES)}; so has the sdist")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--torch", default="torch==2.13.0", help="the torch requirement to install")
    p.add_argument("--torch-index", default="", help="pip options for torch, e.g. --index-url=...")
    p.add_argument("--installed", metavar="VERSION", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.installed:
        check_installed(args.installed)
        return
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="wheel-test-") as tmp:
        tmp = Path(tmp)
        src, dist, venv, work = tmp / "src", tmp / "dist", tmp / "venv", tmp / "work"
        files = source_files()
        for name in files:
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
        print(f"copied the tree's {len(files)} files  ({time.perf_counter() - t0:.0f} s)")
        run(sys.executable, "-m", "build", "--outdir", dist, src)
        (wheel,), (sdist,) = dist.glob("*.whl"), dist.glob("*.tar.gz")
        version = wheel.name.split("-")[1]
        check_contents(wheel, sdist, package_files(files), version)

        run(sys.executable, "-m", "venv", venv)
        pip = [venv / "bin" / "python", "-m", "pip", "install", "-q"]
        run(*pip, *shlex.split(args.torch_index), args.torch)
        run(*pip, f"{wheel}[agents,highway]")
        work.mkdir()
        shutil.copy2(__file__, work / "check_installed.py")
        for name in STANDALONE:
            shutil.copy2(ROOT / "standalone" / name, work / name)
        print(
            run(venv / "bin" / "python", "check_installed.py", "--installed", version, cwd=work),
            end="",
        )
        t1 = time.perf_counter()
    print(f"removed the temporary folder  ({time.perf_counter() - t1:.0f} s)")
    print(f"wheel test passed in {time.perf_counter() - t0:.0f} s")


def check_installed(version: str) -> None:
    """Inside the fresh venv: the installed packages work, outside any checkout."""
    import gymnasium as gym
    import numpy as np

    import rc_agents
    import rc_envs

    here = Path.cwd()
    for module in (rc_envs, rc_agents):
        path = Path(module.__file__).resolve()
        assert Path(sys.prefix).resolve() in path.parents, f"{module.__name__} from {path}"
        assert module.__version__ == version, (module.__name__, module.__version__)
    for env_id, family in FAMILIES.items():
        env = gym.make(env_id)
        spec = rc_envs.reward_spec_of(env)
        assert spec.family == family, (env_id, spec.family)
        obs, _ = env.reset(seed=0)
        env.action_space.seed(0)
        for _ in range(10):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert env.observation_space.contains(obs), env_id
            terms = spec.term_vector(info["reward_terms"])
            assert np.isclose(reward, terms @ spec.weights()), (env_id, reward)
            if terminated or truncated:
                obs, _ = env.reset()
        env.close()
        print(f"{env_id}: {family}, terms {', '.join(spec.terms)}: 10 steps")
    for algo in ("rc_td3", "rc_sac"):
        out = run(sys.executable, "-m", f"rc_agents.{algo}", "--help", cwd=here)
        assert "--env-id" in out and "--switch-rule" in out, out
        print(f"python -m rc_agents.{algo} --help: {len(out.splitlines())} lines")
    for name in STANDALONE:
        run_name = name.removesuffix(".py")
        run(sys.executable, name, "--env-id", "rc_envs/pendulum-swingup-v0",
            "--total-timesteps", "600", "--learning-starts", "200", "--steps-per-iter", "200",
            "--batch-size", "32", "--hidden", "32", "32", "--run-name", run_name, cwd=here)  # fmt: skip
        assert list((here / "runs" / run_name).glob("events.out.tfevents.*")), name
        print(f"python {name}: 600 steps, TensorBoard events in runs/{run_name}")
    print(f"reward-curriculum {rc_envs.__version__} from {Path(rc_envs.__file__).parent.parent}")


if __name__ == "__main__":
    main()
