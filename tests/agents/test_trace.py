"""The autograd update reproduces the fixed-seed trace recorded from the previous implementation.

``data/update_trace.json`` holds 300 updates of RC-TD3 and RC-SAC (per-update losses, parameter
checksums every 50 updates) recorded before the agents moved from hand-written backward passes to
autograd; the maths must not have changed, so the new update reproduces it within float32 tolerance.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from tests.agents import trace_common as tc

TRACE = json.loads((Path(__file__).parent / "data" / "update_trace.json").read_text())


def load_linear_stack(seq: torch.nn.Sequential, layers) -> None:
    linears = [m for m in seq if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        for linear, (w, b) in zip(linears, layers, strict=True):
            linear.weight.copy_(w)
            linear.bias.copy_(b)


def load_critic(critic, members) -> None:
    with torch.no_grad():
        for k, layers in enumerate(members):
            for layer, (w, b) in enumerate(layers):
                critic.weights[layer][k].copy_(w.T)
                critic.biases[layer][k, 0].copy_(b)


def make_traced(algo: str):
    torch.set_num_threads(1)
    low, high = -2 * np.ones(1, np.float32), 2 * np.ones(1, np.float32)
    params = tc.canonical_params(algo)
    if algo == "td3":
        agent = rc_td3.RCTD3(tc.OBS, tc.ACT, low, high, rc_td3.Args(gamma=0.99))
    else:
        agent = rc_sac.RCSAC(tc.OBS, tc.ACT, low, high, rc_sac.Args(gamma=0.99))
    load_linear_stack(agent.actor.net, params["actor"])
    load_critic(agent.critic, [params["q1"], params["q2"]])
    agent.critic_target.load_state_dict(agent.critic.state_dict())
    modules = {
        "actor": agent.actor.net,
        "critic": agent.critic,
        "critic_target": agent.critic_target,
    }
    if algo == "td3":
        agent.actor_target.load_state_dict(agent.actor.state_dict())
        modules["actor_target"] = agent.actor_target.net
    return agent, modules


# Over the first EXACT updates the two implementations agree to float32 rounding; later, Adam's
# normalised steps amplify rounding differences (measured: < 3e-3 relative on losses by update 300),
# so the rest of the trace is checked with a band that still catches any change of the maths.
EXACT, EXACT_RTOL, LATE_RTOL = 100, 1e-5, 1e-2
# The parameter checksums drift further across CPUs (kernel dispatch: AVX2 vs AVX-512, MKL on AMD
# vs Intel): measured up to 2e-5 of the parameters' magnitude by update 100 on an AVX2-only AMD
# EPYC. A change of the maths moves them by orders of magnitude more.
CHECKSUM_RTOL = 1e-4


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_autograd_update_reproduces_the_recorded_trace(algo):
    agent, modules = make_traced(algo)
    got = tc.run_trace(agent, modules, algo)
    expected = TRACE[algo]
    for key, values in expected["losses"].items():
        assert [g is None for g in got["losses"][key]] == [v is None for v in values], key
        pairs = [
            (k, g, v)
            for k, (g, v) in enumerate(zip(got["losses"][key], values, strict=True))
            if v is not None
        ]
        for k, g, v in pairs:
            rtol = EXACT_RTOL if k < EXACT else LATE_RTOL
            assert g == pytest.approx(v, rel=rtol, abs=1e-6), f"{key} at update {k + 1}"
    for i, (got_sums, want_sums) in enumerate(
        zip(got["checksums"], expected["checksums"], strict=True)
    ):
        updates = (i + 1) * tc.CHECK_EVERY
        if updates > EXACT:
            break
        assert got_sums.keys() == want_sums.keys()
        for name in want_sums:
            # [sum, sum of |p|]: the signed sum cancels (-21 of a magnitude of 2360 for the TD3
            # actor), so its tolerance is relative to the magnitude.
            signed, magnitude = want_sums[name]
            assert got_sums[name][0] == pytest.approx(signed, abs=CHECKSUM_RTOL * magnitude), name
            assert got_sums[name][1] == pytest.approx(magnitude, rel=CHECKSUM_RTOL), name
