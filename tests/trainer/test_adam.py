"""trainer/adam.py's FusedAdam against torch.optim.Adam(fused=True): the same parameters after
every step, state dicts that load either way (old checkpoints hold torch's), and no torch._dynamo
import, which is why it exists."""

from __future__ import annotations

import subprocess
import sys

import pytest
import torch
from support.paths import REPO

from trainer.adam import FusedAdam


def _nets() -> tuple[torch.nn.Module, torch.nn.Module]:
    torch.manual_seed(0)
    a = torch.nn.Sequential(torch.nn.Linear(5, 7), torch.nn.ELU(), torch.nn.Linear(7, 3))
    b = torch.nn.Sequential(torch.nn.Linear(5, 7), torch.nn.ELU(), torch.nn.Linear(7, 3))
    b.load_state_dict(a.state_dict())
    return a, b


def _step(net: torch.nn.Module, opt, k: int, skip_last: bool = False) -> None:
    opt.zero_grad(set_to_none=True)
    x = torch.randn(16, 5, generator=torch.Generator().manual_seed(k))
    loss = net(x).pow(2).mean() + 0.1 * net(x).sum()
    loss.backward()
    if skip_last:  # a parameter without a gradient this step (torch leaves it and its state)
        net[2].bias.grad = None
    opt.step()


def _assert_same(a: torch.nn.Module, b: torch.nn.Module) -> None:
    for (name, pa), pb in zip(a.named_parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb), name


def test_every_step_is_bit_identical_to_torch_fused_adam() -> None:
    ours_net, torch_net = _nets()
    ours = FusedAdam(ours_net.parameters(), lr=3e-3)
    ref = torch.optim.Adam(torch_net.parameters(), lr=3e-3, fused=True)
    before = [p.clone() for p in ours_net.parameters()]
    for k in range(6):
        _step(ours_net, ours, k, skip_last=k == 0)
        _step(torch_net, ref, k, skip_last=k == 0)
        _assert_same(ours_net, torch_net)
    assert not any(torch.equal(p, q) for p, q in zip(before, ours_net.parameters(), strict=True))


@pytest.mark.parametrize("direction", ["torch-to-ours", "ours-to-torch"])
def test_state_dicts_load_either_way_and_training_goes_on_the_same(direction: str) -> None:
    ours_net, torch_net = _nets()
    ours = FusedAdam(ours_net.parameters(), lr=1e-2, eps=1e-7)
    ref = torch.optim.Adam(torch_net.parameters(), lr=1e-2, eps=1e-7, fused=True)
    for k in range(3):
        _step(ours_net, ours, k)
        _step(torch_net, ref, k)
    # a fresh optimiser of the other kind takes over from the saved state
    if direction == "torch-to-ours":
        ours = FusedAdam(ours_net.parameters(), lr=1.0)  # lr comes from the state dict
        ours.load_state_dict(ref.state_dict())
        assert ours.lr == 1e-2 and ours.eps == 1e-7
    else:
        ref = torch.optim.Adam(torch_net.parameters(), lr=1.0, fused=True)
        ref.load_state_dict(ours.state_dict())
    for k in range(3, 6):
        _step(ours_net, ours, k)
        _step(torch_net, ref, k)
        _assert_same(ours_net, torch_net)


def test_state_for_other_parameters_is_refused() -> None:
    net, _ = _nets()
    opt = FusedAdam(net.parameters(), lr=1e-3)
    _step(net, opt, 0)
    other = FusedAdam(list(net.parameters())[:2], lr=1e-3)
    with pytest.raises(ValueError, match="other parameters"):
        other.load_state_dict(opt.state_dict())


def test_building_a_learner_does_not_import_dynamo() -> None:
    """What a trainer process pays before its first step when it does not compile."""
    code = (
        "import sys\n"
        "from trainer.config import TrainConfig\n"
        "from trainer.learner import Learner\n"
        "from trainer.methods import get_method\n"
        "from trainer.replay import SequenceReplay\n"
        "cfg = TrainConfig(task='cartpole-swingup', compile='off', batch_size=8, num_samples=4)\n"
        "replay = SequenceReplay(100, 5, 0, 1, 1)\n"
        "Learner(cfg, get_method(cfg), 5, 0, 1, 1, replay, 'cpu', False, None)\n"
        "print(sorted(m for m in sys.modules if m.startswith('torch._dynamo'))[:3])\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]", out.stdout
