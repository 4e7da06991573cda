"""What the API serves besides stored rows, one service per file:

live.py           the live hub: one task polls the store, every SSE subscriber gets its share
viewers.py        viser viewers (`python -m trainer.viewer`) as child processes
rerun_assets.py   the Rerun web viewer's files, taken out of the installed rerun-sdk
pareto.py         an experiment's or a sweep's reward/penalty Pareto plot as a Rerun recording
"""
