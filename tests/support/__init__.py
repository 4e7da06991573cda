"""Helpers shared by the test folders (and bench/): import them as `support.<module>`, since
pytest puts tests/ on sys.path (tests/ has no __init__.py).

    paths.py      where the repository is
    databases.py  copies of the session's migrated SQLite database
    server.py     the server under test: an in-process client, or `anycost serve` as a child
    mjcf.py       a MuJoCo model with every geom type (trainer/scene and the viewers' tests)
    fsfaults.py   a real tmpfs of a few MiB to fill or remount read-only (full and read-only disks)
    jobs.py       tiny job configs, settings for an app that runs jobs, waiting helpers
    recorded.py   the session's tiny training run with recording on, and Chromium pages for it
"""
