"""python -m trainer.viewer: see trainer/viewer/cli.py."""

from trainer.viewer.cli import main

raise SystemExit(main())
