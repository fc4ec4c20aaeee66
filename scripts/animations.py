"""One short animation of every registered rc_envs ID, for the docs site's environment pages.

    python scripts/animations.py                 # every ID -> docs/img/envs/<name>.webp
    python scripts/animations.py rc_envs/PushT-v0 --out /tmp/anim

Each ID runs one seeded clip under the policy its family has here: the reference controllers for
the robot (pure pursuit) and PushT (the scripted pusher), a lane keeper for the highway family, and
for DM Control (and any family without one) random actions low-pass filtered so the motion is
visible (no trained policy). Frames are small and few and written as lossy animated WebP, so every
file stays well under ~150 KB; the clip plays at the env's real speed. Run by ``make animations``,
not by CI: regenerate after adding or changing an env (tests/test_docs.py fails until every ID has
one, referenced from its family's page).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

import rc_envs  # noqa: E402, F401  (registers the IDs)
from rc_envs.pusht.controller import ScriptedPusher  # noqa: E402
from rc_envs.robot.controllers import PurePursuit  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "envs"
QUALITY = 60  # WebP quality: ~60 KB for 50 frames of 240 x 180


def env_ids() -> list[str]:
    """Every registered rc_envs ID, in registration order."""
    return [name for name in gym.registry if name.startswith("rc_envs/")]


def family(env_id: str) -> str:
    """The package of the ID's entry point (``dmc``, ``robot``, ``pusht``, ``highway``): the name
    of its page, ``docs/envs/<family>.md``."""
    entry = gym.spec(env_id).entry_point
    return entry.split(":")[0].split(".")[1] if isinstance(entry, str) else "other"


def animation_name(env_id: str) -> str:
    """The file name of the ID's animation: ``rc_envs/finger-spin-v0`` -> ``finger-spin-v0.webp``."""
    return env_id.split("/", 1)[1] + ".webp"


Policy = Callable[[np.ndarray], np.ndarray]


def smoothed_random(env: gym.Env, seed: int, keep: float = 0.8) -> Policy:
    """Uniform random actions filtered by ``a <- keep a + (1 - keep) u``."""
    rng = np.random.default_rng(seed)
    space = env.action_space
    state = {"a": np.zeros(space.shape)}

    def policy(obs: np.ndarray) -> np.ndarray:
        u = rng.uniform(space.low, space.high)
        state["a"] = keep * state["a"] + (1.0 - keep) * u
        return state["a"].astype(space.dtype)

    return policy


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class LaneKeeper:
    """Steers the ego car of a highway-family env to a lane's centre (the lateral and heading loops
    of highway-env's ``ControlledVehicle.steering_control``, softened for 5 Hz control). With a
    throttle it holds ``speed`` and slows behind the car ahead; without one (the racetrack's
    constant speed) it moves to the other lane when a car is less than ``overtake`` m ahead.
    Reads the simulation, not the observation."""

    env: gym.Env
    speed: float = 24.0
    overtake: float = 25.0  # m
    lookahead: float = 0.5  # s
    lateral_gain: float = 0.6  # 1/s
    heading_gain: float = 1.5  # 1/s
    lane_id: int | None = None

    def reset(self) -> None:
        self.lane_id = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        sim = self.env.unwrapped.sim
        car, road = sim.vehicle, sim.road
        lanes = road.network.all_side_lanes(car.lane_index)
        ids = [index[2] for index in lanes]
        if self.lane_id not in ids:
            self.lane_id = car.lane_index[2]
        target = (*car.lane_index[:2], self.lane_id)
        front, _ = road.neighbour_vehicles(car, target)
        gap = math.inf if front is None else car.lane_distance_to(front) - car.LENGTH
        steer_only = self.env.action_space.shape == (1,)
        if steer_only and gap < self.overtake and len(ids) > 1:
            self.lane_id = ids[(ids.index(self.lane_id) + 1) % len(ids)]
            target = (*car.lane_index[:2], self.lane_id)
        lane = road.network.get_lane(target)
        s, lateral = lane.local_coordinates(car.position)
        speed = max(car.speed, 1.0)
        ahead = lane.heading_at(s + speed * self.lookahead)
        heading = ahead + math.asin(np.clip(-self.lateral_gain * lateral / speed, -0.5, 0.5))
        rate = self.heading_gain * _wrap(heading - car.heading)
        slip = math.asin(np.clip(0.5 * car.LENGTH / speed * rate, -1.0, 1.0))
        steering = float(np.clip(math.atan(2.0 * math.tan(slip)) / (math.pi / 4), -1.0, 1.0))
        if steer_only:
            return np.array([steering], dtype=np.float32)
        want = min(self.speed, front.speed + 0.5 * (gap - 2.0 * speed)) if front else self.speed
        throttle = float(np.clip((want - car.speed) / 5.0, -1.0, 1.0))
        return np.array([throttle, steering], dtype=np.float32)


@dataclass(frozen=True)
class Clip:
    """How one family is filmed: the kwargs of ``gym.make``, the steps to run, every how many
    steps a frame is kept, and the policy for the made env."""

    kwargs: dict
    steps: int
    every: int
    policy: Callable[[gym.Env, int], Policy]


def _reference(controller: Callable[[gym.Env], object]) -> Callable[[gym.Env, int], Policy]:
    def make(env: gym.Env, seed: int) -> Policy:
        policy = controller(env)
        policy.reset()
        return policy

    return make


CLIPS = {
    "dmc": Clip({"width": 240, "height": 180}, steps=250, every=5, policy=smoothed_random),
    "robot": Clip(
        {"width": 240, "height": 240}, steps=300, every=4, policy=_reference(PurePursuit.for_env)
    ),
    "pusht": Clip(
        {"width": 240, "height": 240},
        steps=300,
        every=4,
        policy=_reference(lambda env: ScriptedPusher()),
    ),
    "highway": Clip(
        {"config": {"screen_width": 480, "screen_height": 120}},
        steps=75,
        every=1,
        policy=_reference(LaneKeeper),
    ),
}
RACETRACK = {"config": {"screen_width": 240, "screen_height": 240}}
DEFAULT = Clip({}, steps=200, every=4, policy=smoothed_random)


def frames(env_id: str, seed: int = 0) -> tuple[list[np.ndarray], float]:
    """The clip's frames and the seconds each one shows (the env's real time)."""
    clip = CLIPS.get(family(env_id), DEFAULT)
    kwargs = RACETRACK if env_id == "rc_envs/racetrack-v0" else clip.kwargs
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    try:
        obs, _ = env.reset(seed=seed)
        policy = clip.policy(env, seed)
        shots = [env.render()]
        for step in range(1, clip.steps + 1):
            obs, _, terminated, truncated, _ = env.step(policy(obs))
            if step % clip.every == 0 or terminated or truncated:
                shots.append(env.render())
            if terminated or truncated:
                break
        fps = env.metadata.get("render_fps") or 1.0 / env.unwrapped.dt
    finally:
        env.close()
    return shots, clip.every / fps


def write_webp(path: Path, shots: list[np.ndarray], seconds: float) -> None:
    """An animated, looping, lossy WebP."""
    images = [Image.fromarray(np.ascontiguousarray(frame)) for frame in shots]
    ms = max(40, round(1000 * seconds))
    images[0].save(
        path, format="WEBP", save_all=True, append_images=images[1:], duration=ms, loop=0,
        quality=QUALITY, method=6,
    )  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("ids", nargs="*", help="IDs to film (default: every registered one)")
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    total = 0
    for env_id in args.ids or env_ids():
        shots, seconds = frames(env_id, args.seed)
        path = args.out / animation_name(env_id)
        write_webp(path, shots, seconds)
        size = path.stat().st_size
        total += size
        print(f"{path}: {len(shots)} frames, {size / 1024:.0f} KB")
    print(f"total {total / 1024:.0f} KB")


if __name__ == "__main__":
    main()
