"""Watch the pure-pursuit baseline drive: ``python -m rc_envs.robot.demo``.

Runs one episode per seed and saves an animated GIF (needs ``imageio``) and the last frame as PNG
(no extra dependency). ``--snapshots DIR`` instead writes one start frame per map kind.

    python -m rc_envs.robot.demo --kind hall --seed 3 --out runs/robot_demo.gif
    python -m rc_envs.robot.demo --snapshots docs/img
"""

from __future__ import annotations

import argparse
import os
import struct
import zlib
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import rc_envs  # noqa: E402, F401  (registers the IDs)
from rc_envs.robot.controllers import PurePursuit  # noqa: E402
from rc_envs.robot.maps import KINDS  # noqa: E402


def write_png(path: Path, frame: np.ndarray) -> None:
    """Write an ``(h, w, 3) uint8`` image as PNG with the standard library only."""
    h, w, _ = frame.shape
    raw = b"".join(b"\x00" + frame[i].tobytes() for i in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    path.write_bytes(png)


def run_episode(kind: str | None, seed: int, size: int, every: int) -> tuple[list, dict, int]:
    """Frames (every ``every`` steps and the last), the last info, and the episode length."""
    env = gym.make("rc_envs/MobileRobot-v0", render_mode="rgb_array", width=size, height=size)
    policy = PurePursuit.for_env(env)
    obs, _ = env.reset(seed=seed, options={"kind": kind} if kind else None)
    frames, steps = [env.render()], 0
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        steps += 1
        if steps % every == 0 or terminated or truncated:
            frames.append(env.render())
        if terminated or truncated:
            env.close()
            return frames, info, steps


def snapshots(out_dir: Path, size: int, seed: int) -> list[Path]:
    """One PNG per map kind, at the start of an episode."""
    out_dir.mkdir(parents=True, exist_ok=True)
    env = gym.make("rc_envs/MobileRobot-v0", render_mode="rgb_array", width=size, height=size)
    paths = []
    for i, kind in enumerate(KINDS):
        env.reset(seed=seed, options={"kind": kind})
        path = out_dir / f"robot_map{i}_{kind}.png"
        write_png(path, env.render())
        paths.append(path)
    env.close()
    return paths


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kind", choices=KINDS, default=None, help="map kind (default: random)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("runs/robot_demo.gif"))
    p.add_argument("--size", type=int, default=320, help="frame width and height in pixels")
    p.add_argument("--every", type=int, default=2, help="keep every n-th frame in the GIF")
    p.add_argument("--snapshots", type=Path, default=None, help="write one PNG per map kind here")
    args = p.parse_args(argv)
    if args.snapshots is not None:
        for path in snapshots(args.snapshots, args.size, args.seed):
            print(f"wrote {path}")
        return
    frames, info, steps = run_episode(args.kind, args.seed, args.size, args.every)
    print(f"outcome: {info['outcome']} after {steps} steps")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    png = args.out.with_suffix(".png")
    write_png(png, frames[-1])
    print(f"wrote {png}")
    try:
        import imageio.v2 as imageio
    except ImportError:
        print("imageio is not installed: skipped the GIF (pip install imageio)")
        return
    imageio.mimsave(args.out.with_suffix(".gif"), frames, duration=0.1 * args.every, loop=0)
    print(f"wrote {args.out.with_suffix('.gif')}")


if __name__ == "__main__":
    main()
