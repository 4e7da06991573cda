"""Default layouts: what a recording shows when it is opened, before the user rearranges it.

Entity layout shared by the recordings (the writers in rollout.py and recorder.py use these
names):

    /world/...                  MuJoCo scene (scene.py)
    /series/action/<actuator>   one scalar series per action dimension (env units)
    /series/reward, /series/cost/<name>
    /series/critic/{q_r, v_bar, margin}, /series/critic/q_c/<name>, /series/critic/lambda
    /series/goal/z              conditional tasks
    /lambda/heatmap             λ'(s) tensor over the task's two heatmap dimensions
    /metrics/<key>              training recording: the run's metrics (train_step timeline)
"""

from __future__ import annotations

import numpy as np
import rerun.blueprint as rrb

HEATMAP = "lambda/heatmap"


def _heatmap_view() -> rrb.TensorView:
    return rrb.TensorView(
        origin=HEATMAP,
        name="λ'(s) heatmap",
        scalar_mapping=rrb.TensorScalarMapping(colormap="viridis"),
    )


def rollout_blueprint(
    has_lambda: bool,
    track: str | None = None,
    eye: tuple[np.ndarray, np.ndarray] | None = None,
) -> rrb.Blueprint:
    """3D scene left; actions, reward/cost, critic values (and λ' and its heatmap) right.

    `track` is an entity the camera follows and `eye` its (position, look target) at the
    start: without them the camera frames the whole scene, and a 200 m floor hides the agent.
    """
    side: list = [
        rrb.TimeSeriesView(origin="/series/action", name="actions"),
        rrb.TimeSeriesView(name="reward and cost", contents=["/series/reward", "/series/cost/**"]),
        rrb.TimeSeriesView(
            name="Q_r, V̄_r, margin, Q_c", contents=["/series/critic/**", "- /series/critic/lambda"]
        ),
    ]
    if has_lambda:
        side += [
            rrb.TimeSeriesView(origin="/series/critic/lambda", name="λ'(s_t)"),
            _heatmap_view(),
        ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin="/world",
                name="scene",
                eye_controls=rrb.EyeControls3D(
                    position=None if eye is None else eye[0],
                    look_target=None if eye is None else eye[1],
                    eye_up=[0, 0, 1],
                    tracking_entity=track,
                ),
            ),
            # the heatmap gets twice a series' height: it is a picture, not a line
            rrb.Vertical(*side, row_shares=[1] * (len(side) - has_lambda) + [2] * has_lambda),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="sim_time", expanded=True),
        collapse_panels=True,
    )


def training_blueprint() -> rrb.Blueprint:
    """The run's metrics as time series beside the λ'(s) heatmap, on the train_step timeline."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Grid(
                rrb.TimeSeriesView(origin="/metrics/eval", name="eval"),
                rrb.TimeSeriesView(origin="/metrics/lagrange", name="lagrange"),
                rrb.TimeSeriesView(origin="/metrics/critic", name="critic"),
                rrb.TimeSeriesView(origin="/metrics/train", name="train"),
            ),
            _heatmap_view(),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="train_step", expanded=True),
        collapse_panels=True,
    )
