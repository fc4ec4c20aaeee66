"""The single-file agents in ``standalone/`` repeat the library's on purpose; these tests keep them
from drifting apart. From the library agent's state (networks, targets, warm Adam moments) and one
batch, one update of the single-file agent gives the library's parameters, targets and losses
(TD3: a critic-only step and a delayed actor step); their curriculum switches at the library's
checks with the library's Gamma under every rule; their per-family defaults are the library's;
they import nothing but the packages they name. ``test_curriculum_learning.py`` trains them too.

Not bit for bit: the files use two ``nn.Linear`` critics, ``F.mse_loss`` and ``torch.optim.Adam``'s
default kernel where the library batches the twins (``torch.baddbmm``) and uses fused Adam, which
round differently (measured: at most 3e-8 apart after an update). ``ATOL`` is 1e-6, and every
compared network moves by more than 100 ``ATOL`` in the update, so a change of the maths shows.
"""

from __future__ import annotations

import ast

import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from rc_agents.config import resolve, resolve_switch
from rc_agents.curriculum import RewardCurriculum, headroom_floor, scale_free_margin
from rc_envs import RewardSpec
from tests.agents.standalone_files import STANDALONE, standalone_sac, standalone_td3

ATOL = 1e-6
OBS, ACT, B = 5, 2, 64
LOW, HIGH = np.array([-1.0, -1.0], np.float32), np.array([1.0, 3.0], np.float32)
SPEC = RewardSpec(
    terms=("task", "action", "smooth"),
    base={"task": 1.0},
    constraint={"action": 1.0, "smooth": 0.5},
    w_c=2.0,
    bounds={"task": (0.0, 1.0), "action": (-1.0, 0.0), "smooth": (-2.0, 0.0)},
)
PHASE_0 = torch.as_tensor(SPEC.base_weights(), dtype=torch.float32)
PHASE_1 = torch.as_tensor(SPEC.weights(), dtype=torch.float32)


def batch(seed: int) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {
        "obs": torch.randn(B, OBS, generator=g),
        "actions": torch.rand(B, ACT, generator=g) * 2 - 1,
        "terms": torch.randn(B, 3, generator=g),
        "terminated": (torch.rand(B, generator=g) < 0.2).float(),
        "next_obs": torch.randn(B, OBS, generator=g),
    }


def as_linear(twin: list[torch.Tensor]) -> list[torch.Tensor]:
    """A ``TwinCritic``'s tensors ``[W_0, .., W_k, b_0, .., b_k]`` (shapes ``(2, in, out)`` and
    ``(2, 1, out)``; parameters or their Adam moments) in the order of the single-file agent's
    ``[*qf1.parameters(), *qf2.parameters()]`` and in ``nn.Linear``'s shapes."""
    k = len(twin) // 2
    return [
        t
        for member in (0, 1)
        for w, b in zip(twin[:k], twin[k:], strict=True)
        for t in (w[member].T, b[member, 0])
    ]


def copy_adam(src: torch.optim.Adam, src_params, dst: torch.optim.Adam, dst_params, view=list):
    """``dst``'s moments and step count set to ``src``'s (``view`` maps src's tensor order and
    shapes to dst's)."""
    states = [src.state[p] for p in src_params]
    for key in ("exp_avg", "exp_avg_sq"):
        for p, t in zip(dst_params, view([s[key] for s in states]), strict=True):
            dst.state[p][key] = t.clone()
    for p in dst_params:
        dst.state[p]["step"] = states[0]["step"].clone()


def copy_params(dst_params, tensors) -> None:
    with torch.no_grad():
        for p, t in zip(dst_params, tensors, strict=True):
            p.copy_(t)


def qf_params(agent, target: bool = False) -> list[torch.Tensor]:
    suffix = "_target" if target else ""
    return [
        *getattr(agent, "qf1" + suffix).parameters(),
        *getattr(agent, "qf2" + suffix).parameters(),
    ]


HYPER = {"gamma": 0.9, "learning_rate": 1e-3, "tau": 0.5}  # targets that move visibly in one step


def flags(module, **overrides):
    args = module.parse_args(["--device", "cpu"])
    for name, value in {**HYPER, **overrides}.items():
        setattr(args, name, value)
    return args


def warm_library(agent, updates: int = 3) -> None:
    """A few updates, so the Adam moments are not those of a first step (whose update is about
    lr * sign(gradient) whatever a loss's scale)."""
    for k in range(updates):
        torch.manual_seed(k)
        agent.update(batch(k), PHASE_0)
    agent.end_iteration()


def from_library(lib, sa) -> None:
    """The single-file agent ``sa`` in the state of the library agent ``lib``."""
    sa.actor.load_state_dict(lib.actor.state_dict())
    copy_adam(
        lib.actor_opt, list(lib.actor.parameters()), sa.actor_optimizer, list(sa.actor.parameters())
    )
    copy_params(qf_params(sa), as_linear(list(lib.critic.parameters())))
    copy_params(qf_params(sa, target=True), as_linear(list(lib.critic_target.parameters())))
    copy_adam(
        lib.critic_opt, list(lib.critic.parameters()), sa.q_optimizer, qf_params(sa), as_linear
    )
    if hasattr(lib, "actor_target"):  # TD3
        sa.actor_target.load_state_dict(lib.actor_target.state_dict())
        sa.updates = lib.updates
    else:  # SAC
        copy_params([sa.log_alpha], [lib.log_alpha])
        copy_adam(lib.alpha_opt, [lib.log_alpha], sa.a_optimizer, [sa.log_alpha])


def networks(lib, sa) -> dict[str, tuple[list[torch.Tensor], list[torch.Tensor]]]:
    """Each network's tensors, the library's and the single-file agent's, in the same order."""
    pairs = {
        "actor": (list(lib.actor.parameters()), list(sa.actor.parameters())),
        "critic": (as_linear(list(lib.critic.parameters())), qf_params(sa)),
        "critic_target": (as_linear(list(lib.critic_target.parameters())), qf_params(sa, True)),
    }
    if hasattr(lib, "actor_target"):
        pairs["actor_target"] = (
            list(lib.actor_target.parameters()),
            list(sa.actor_target.parameters()),
        )
    if hasattr(lib, "log_alpha"):
        pairs["log_alpha"] = ([lib.log_alpha], [sa.log_alpha])
    return pairs


def step_both(lib, sa, seed: int, weights: torch.Tensor):
    """One update of each on the same batch with the same torch draws; the library's losses, the
    single-file agent's, and how far each network of the library moved."""
    before = {k: [t.detach().clone() for t in lib_t] for k, (lib_t, _) in networks(lib, sa).items()}
    data = batch(seed)
    torch.manual_seed(seed)
    lib.update(data, weights)
    torch.manual_seed(seed)
    sa_losses = sa.update(data, weights)
    moved = {
        k: max((t - b).abs().max().item() for t, b in zip(lib_t, before[k], strict=True))
        for k, (lib_t, _) in networks(lib, sa).items()
    }
    return lib.end_iteration(), sa_losses, moved


def assert_same_networks(lib, sa) -> None:
    for name, (lib_t, sa_t) in networks(lib, sa).items():
        for a, b in zip(lib_t, sa_t, strict=True):
            torch.testing.assert_close(
                b.detach(), a.detach(), rtol=0, atol=ATOL, msg=lambda m, name=name: f"{name}: {m}"
            )


def test_one_td3_update_gives_the_librarys_numbers():
    torch.manual_seed(0)
    lib = rc_td3.RCTD3(OBS, ACT, LOW, HIGH, rc_td3.Args(**HYPER))
    sa = standalone_td3.RCTD3(OBS, ACT, LOW, HIGH, flags(standalone_td3))
    warm_library(lib)  # updates 1-3: the actor moved at update 2
    from_library(lib, sa)
    assert_same_networks(lib, sa)

    # update 4: critic, delayed actor and all targets
    stats, (qf_loss, fit), moved = step_both(lib, sa, 4, PHASE_0)
    assert min(moved.values()) > 100 * ATOL, moved
    assert_same_networks(lib, sa)
    assert fit.item() == pytest.approx(stats["fit_loss_iter"], rel=1e-6)
    assert qf_loss.item() == pytest.approx(stats["critic_loss"], rel=1e-6)

    # update 5: the critic alone, on the full reward
    stats, (qf_loss, fit), moved = step_both(lib, sa, 5, PHASE_1)
    assert fit is None and stats["fit_loss_iter"] is None
    assert moved["critic"] > 100 * ATOL and moved["actor"] == moved["critic_target"] == 0
    assert_same_networks(lib, sa)
    assert qf_loss.item() == pytest.approx(stats["critic_loss"], rel=1e-6)


@pytest.mark.parametrize(
    "weights, alpha_init",
    [(PHASE_0, 1.0), (PHASE_1, 1.0), (PHASE_1, 1e-4)],
    ids=["phase-0", "phase-1", "alpha-floor"],
)
def test_one_sac_update_gives_the_librarys_numbers(weights, alpha_init):
    torch.manual_seed(0)
    lib = rc_sac.RCSAC(OBS, ACT, LOW, HIGH, rc_sac.Args(**HYPER, alpha_init=alpha_init))
    sa = standalone_sac.RCSAC(OBS, ACT, LOW, HIGH, flags(standalone_sac, alpha_init=alpha_init))
    warm_library(lib)
    from_library(lib, sa)
    assert_same_networks(lib, sa)

    stats, (qf_loss, fit, entropy), moved = step_both(lib, sa, 4, weights)
    if alpha_init == 1e-4:  # alpha stays at its floor alpha_min = 1e-4
        assert sa.log_alpha.item() == lib.log_alpha.item() == pytest.approx(np.log(1e-4))
        del moved["log_alpha"]
    assert min(moved.values()) > 100 * ATOL, moved
    assert_same_networks(lib, sa)
    assert fit.item() == pytest.approx(stats["fit_loss_iter"], rel=1e-6)
    assert qf_loss.item() == pytest.approx(stats["critic_loss"], rel=1e-6)
    assert entropy.item() == pytest.approx(stats["entropy"], rel=1e-6)


# ------------------------------------------------------------------ the curriculum

# The fit losses the checks are offered: a critic learning its values (J from 0.4 down to -1.6),
# and one already past the bounds' lowest J = -V+ = -10 (where headroom asks for no margin).
LEARNING = [None, None, -0.3, 0.4, -0.2, -0.6, -0.9, -1.1, -1.0, -1.3, -1.2, -1.4, -1.5, -1.6]
PAST_THE_BOUND = [None, -12.0, -12.5, -13.0, -13.5, -14.0, -14.5, -15.0]
PAPER = {"switch_rule": "paper", "switch_threshold": -1.0}


def library_curriculum(mode: str, gamma: float, patience: int, rule=None, **kw):
    if mode != "auto" or rule == "paper":
        return RewardCurriculum(SPEC, mode, patience=patience, rule="paper", **kw)
    if rule == "headroom":
        return RewardCurriculum(SPEC, mode, patience=patience, rule=rule, fraction=0.05,
                                floor=headroom_floor(SPEC, gamma))  # fmt: skip
    margin = scale_free_margin(SPEC, gamma, 0.05)
    return RewardCurriculum(SPEC, mode, patience=patience, rule=rule, margin=margin)


@pytest.mark.parametrize("module", [standalone_td3, standalone_sac], ids=["td3", "sac"])
@pytest.mark.parametrize("fit_losses", [LEARNING, PAST_THE_BOUND], ids=["learning", "past-bound"])
@pytest.mark.parametrize(
    "mode, flags_, lib_kw",
    [
        ("auto", PAPER, {"rule": "paper", "threshold": -1.0}),
        ("auto", {"switch_rule": "headroom"}, {"rule": "headroom"}),
        ("auto", {"switch_rule": "scale-free"}, {"rule": "scale-free"}),
        ("static", {"switch_step": 7000}, {"switch_step": 7000}),
        ("off", {}, {}),
    ],
    ids=["paper", "headroom", "scale-free", "static", "off"],
)
def test_the_curriculum_switches_at_the_librarys_check_with_its_gamma(
    module, fit_losses, mode, flags_, lib_kw
):
    gamma = 0.9
    args = flags(module, curriculum=mode, switch_patience=3, switch_fraction=0.05, **flags_)
    module.resolve_defaults(args, None)
    ours, theirs = module.Curriculum(SPEC, args), library_curriculum(mode, gamma, 3, **lib_kw)
    for step, fit_loss in enumerate(fit_losses, 1):
        assert ours.observe(1000 * step, fit_loss) == theirs.observe(1000 * step, fit_loss), step
        assert ours.threshold() == theirs.current_threshold, step
        assert (ours.phase, ours.below) == (theirs.phase, theirs.below), step
        assert torch.equal(ours.weights(), theirs.weights())
    assert ours.switch_step == theirs.switch_step
    assert mode == "off" or theirs.switch_step is not None  # each mode's rule fired


@pytest.mark.parametrize(
    "module, library", [(standalone_td3, rc_td3), (standalone_sac, rc_sac)], ids=["td3", "sac"]
)
@pytest.mark.parametrize("family", ["dmc", "robot", "highway", None])
def test_the_per_family_defaults_are_the_librarys(module, library, family):
    args = module.parse_args([])
    module.resolve_defaults(args, family)
    others = {k: v for k, v in library.DEFAULTS.items() if k != "switch_threshold"}
    paper_threshold = library.DEFAULTS["switch_threshold"].get(family)
    expected = resolve_switch(resolve(library.Args(), family, others), family, paper_threshold)
    names = ["gamma", "switch_rule", "switch_threshold"]
    if expected.switch_rule != "paper":
        names.append("switch_fraction")
    if library is rc_td3:
        names.append("exploration_noise_start")
        if expected.exploration_noise_start is None:  # no annealing: the flag's final value
            expected.exploration_noise_start = expected.exploration_noise
    for name in names:
        assert getattr(args, name) == getattr(expected, name), name


@pytest.mark.parametrize("name", ["rc_td3", "rc_sac"])
def test_a_single_file_agent_imports_only_what_it_names(name):
    tree = ast.parse((STANDALONE / f"{name}.py").read_text(encoding="utf-8"))
    roots = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
             for alias in node.names}  # fmt: skip
    roots |= {node.module.split(".")[0] for node in ast.walk(tree)
              if isinstance(node, ast.ImportFrom)}  # fmt: skip
    stdlib = {"__future__", "argparse", "copy", "math", "time"}
    assert roots - stdlib == {"gymnasium", "numpy", "torch", "rc_envs"}
