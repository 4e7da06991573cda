"""What both 3D viewers show, written once: the Rerun recorder (trainer/recording/) and the viser
viewer (trainer/viewer/) each turn these into their own archetypes or scene nodes.

    model.py     what a MuJoCo model says about drawing it: geom colours, visible geoms, names,
                 plane extents, mesh and heightfield data
    meshes.py    numpy triangle meshes for geoms without a primitive (capsule, cylinder,
                 ellipsoid, plane, heightfield) and a floor's grid lines
    colormap.py  viridis, the colour scale of every λ heatmap
    heatmap.py   λ(s) heatmap grids over a task's two heatmap axes, and their image
    probe.py     the critic's λ'(s[, z]) clamped as the learner uses it, Q_r, Q_c and V̄_r
    rollout.py   the recorded-rollout .npz format (artifact kind "rollout-states")

Nothing here imports rerun or viser, and only probe.py imports torch, so a viewer pays only for
what it uses; this ``__init__`` imports nothing.
"""
