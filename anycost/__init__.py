"""anycost's public tracking client: log runs from any script to the anycost store.

    import anycost
    with anycost.start_run(name="baseline", config={"lr": 1e-3}) as run:
        run.log_metric("loss", 0.5)

The client lives in storage/client.py (beside the Tracker the trainer uses); this package is its
public name. See the README's "Log from your own script".
"""

from storage.client import ActiveRun, start_run

__all__ = ["ActiveRun", "start_run"]
