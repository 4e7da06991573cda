"""Helpers shared by the test folders (and bench/): import them as `support.<module>`, since
pytest puts tests/ on sys.path (tests/ has no __init__.py).

    server.py   the server under test: an in-process client, or `anycost serve` as a child
    mjcf.py     a MuJoCo model with every geom type (trainer/scene and the viewers' tests)
"""
