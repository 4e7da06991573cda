"""Entry point: ``python -m trainer --task cartpole-swingup --method constrained …``."""

from trainer.cli import main

raise SystemExit(main())
