"""Importers of runs logged by other trackers (`anycost import tensorboard|mlflow`): each reads
the other tool's files or client and writes through the Tracker, so an import lands in a local
store or on a server alike."""
