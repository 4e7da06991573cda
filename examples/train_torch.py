"""Log a plain PyTorch training loop to anycost: fit a small network to a noisy sine.

    uv run python examples/train_torch.py                 # into ./data (what `make run` shows)
    ANYCOST_TRACKING_URI=http://127.0.0.1:8000 uv run python examples/train_torch.py
    uv run python examples/train_torch.py --steps 2000 --lr 3e-3

The run appears on the dashboard's Runs page while it trains: its config, a loss curve per step,
the validation loss every 50 steps, a figure of the fit and the trained weights as files. Ctrl-C
ends it `killed`, an exception `failed`, the end of the script `succeeded`.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import torch

import anycost


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=500)
    p.add_argument("--lr", type=float, default=1e-2)
    p.add_argument("--hidden", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch.manual_seed(args.seed)
    x = torch.linspace(-math.pi, math.pi, 256)[:, None]
    y = torch.sin(x) + 0.1 * torch.randn_like(x)
    train, val = slice(0, None, 2), slice(1, None, 2)
    net = torch.nn.Sequential(
        torch.nn.Linear(1, args.hidden), torch.nn.Tanh(), torch.nn.Linear(args.hidden, 1)
    )
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)

    with anycost.start_run(name=f"sine-h{args.hidden}", experiment="examples", config=vars(args),
                           tags=["example"]) as run:  # fmt: skip
        run.log_params({"data": {"points": len(x), "noise": 0.1}})
        for step in range(args.steps):
            loss = torch.nn.functional.mse_loss(net(x[train]), y[train])
            opt.zero_grad()
            loss.backward()
            opt.step()
            run.log_metric("train/loss", loss.item(), step=step)
            if step % 50 == 0 or step == args.steps - 1:
                with torch.no_grad():
                    val_loss = torch.nn.functional.mse_loss(net(x[val]), y[val]).item()
                run.log_metrics({"val/loss": val_loss}, step=step)
        run.set_tags({"converged": val_loss < 0.05})
        with tempfile.TemporaryDirectory() as tmp:
            weights = Path(tmp) / "sine_net.pt"
            torch.save(net.state_dict(), weights)
            run.log_artifact(weights, kind="model")
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            return  # the figure is optional: matplotlib is not an anycost dependency
        fig, ax = plt.subplots(figsize=(5, 3))
        ax.plot(x, y, ".", ms=3, label="data")
        ax.plot(x, net(x).detach(), label="fit")
        ax.legend()
        run.log_figure("fit", fig)
        print(f"run {run.id}: val/loss {val_loss:.4f}")


if __name__ == "__main__":
    main()
