"""The viser viewer: replay recorded rollouts and run (conditional) policies live.

Launched as its own process (``python -m trainer.viewer``, ``anycost view``); the backend starts
it through backend/services/viewers.py and never imports it. scene.py draws the MuJoCo model,
replay.py and live.py are the two modes, cli.py the entry point; policy.py opens a checkpoint
and record.py records a rollout from it. Geometry, colour map, λ probe and the rollout format
are ``trainer/scene/``'s, shared with the Rerun recorder.
"""
