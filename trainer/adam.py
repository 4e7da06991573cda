"""Adam (Kingma & Ba, 2015) on one parameter group, by the kernel torch.optim.Adam(fused=True)
runs, without torch.optim.Optimizer.

Why not torch.optim: Optimizer's constructor and its state_dict methods are wrapped in
``torch._disable_dynamo``, which imports torch._dynamo (and with it sympy) on their first call.
On this 2-core machine that import took as long as importing torch itself (3–10 s, by load),
paid by every trainer process before its first step although a run that does not compile never
uses Dynamo. This class calls the same fused kernel (``torch._fused_adam_``) with the same state,
so a step is bit-identical to torch's (tests/trainer/test_adam.py), and its state_dict is
torch.optim.Adam's format, so checkpoints load both ways.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import torch


class FusedAdam:
    """Adam without weight decay or AMSGrad: the learner's optimiser for one set of parameters."""

    def __init__(
        self,
        params: Iterable[torch.nn.Parameter],
        lr: float,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.params = list(params)
        self.lr, self.betas, self.eps = float(lr), (float(betas[0]), float(betas[1])), float(eps)
        # per parameter, created on its first step as torch does: step (float32 scalar tensor,
        # as the fused kernel wants it), first and second moment estimates
        self.state: dict[int, dict[str, torch.Tensor]] = {}

    def zero_grad(self, set_to_none: bool = True) -> None:
        for p in self.params:
            if set_to_none:
                p.grad = None
            elif p.grad is not None:
                p.grad.zero_()

    @torch.no_grad()
    def step(self) -> None:
        """One Adam step on every parameter that has a gradient."""
        with_grad = [(i, p) for i, p in enumerate(self.params) if p.grad is not None]
        if not with_grad:
            return
        for i, p in with_grad:
            if i not in self.state:
                self.state[i] = {
                    "step": torch.zeros((), dtype=torch.float32, device=p.device),
                    "exp_avg": torch.zeros_like(p, memory_format=torch.preserve_format),
                    "exp_avg_sq": torch.zeros_like(p, memory_format=torch.preserve_format),
                }
        states = [self.state[i] for i, _ in with_grad]
        steps = [s["step"] for s in states]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(
            [p for _, p in with_grad],
            [p.grad for _, p in with_grad],
            [s["exp_avg"] for s in states],
            [s["exp_avg_sq"] for s in states],
            [],  # max_exp_avg_sqs: AMSGrad off
            steps,
            amsgrad=False, lr=self.lr, beta1=self.betas[0], beta2=self.betas[1],
            weight_decay=0.0, eps=self.eps, maximize=False, grad_scale=None, found_inf=None,
        )  # fmt: skip

    # --- torch.optim.Adam's state_dict format --------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        group = {
            "lr": self.lr, "betas": self.betas, "eps": self.eps, "weight_decay": 0.0,
            "amsgrad": False, "maximize": False, "foreach": None, "capturable": False,
            "differentiable": False, "fused": True, "decoupled_weight_decay": False,
            "params": list(range(len(self.params))),
        }  # fmt: skip
        state = {i: {k: v.clone() for k, v in s.items()} for i, s in self.state.items()}
        return {"state": state, "param_groups": [group]}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Load a state dict of this class or of torch.optim.Adam over the same parameters, its
        hyper-parameters included (as torch.optim does); ValueError naming what differs."""
        groups = state_dict.get("param_groups", [])
        if len(groups) != 1 or len(groups[0].get("params", ())) != len(self.params):
            raise ValueError(
                f"optimiser state for other parameters than these {len(self.params)} tensors"
            )
        group = groups[0]
        if group.get("amsgrad") or group.get("weight_decay") or group.get("maximize"):
            raise ValueError("optimiser state of an Adam with AMSGrad, weight decay or maximize")
        self.lr = float(group["lr"])
        self.betas = (float(group["betas"][0]), float(group["betas"][1]))
        self.eps = float(group["eps"])
        position = {pid: i for i, pid in enumerate(group["params"])}
        self.state = {}
        for pid, s in state_dict.get("state", {}).items():
            p = self.params[position[pid]]
            if s["exp_avg"].shape != p.shape:
                raise ValueError(f"optimiser state of shape {tuple(s['exp_avg'].shape)} for a "
                                 f"parameter of shape {tuple(p.shape)}")  # fmt: skip
            self.state[position[pid]] = {
                "step": torch.tensor(float(s["step"]), dtype=torch.float32, device=p.device),
                "exp_avg": s["exp_avg"].to(p.device, p.dtype).clone(),
                "exp_avg_sq": s["exp_avg_sq"].to(p.device, p.dtype).clone(),
            }
