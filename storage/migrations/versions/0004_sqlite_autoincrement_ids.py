"""SQLite: runs, artifacts, jobs and sweeps ids never reused (AUTOINCREMENT)

Without AUTOINCREMENT SQLite gives the largest id out again once its row is deleted: a new run
got a deleted run's id, so links to the old run (and its `runs/<id>/` directory, had anything
been left there) led to the new one; likewise artifact ids (download links), job ids (log
streams) and sweep ids (their runs carry the tag `sweep:<id>`). PostgreSQL sequences never reuse
ids: nothing to do there.

The tables are rebuilt (SQLite cannot alter a table's AUTOINCREMENT). storage.migrate runs
migrations with foreign keys off, as SQLite's procedure for rebuilding a table asks: with them on,
dropping the old `runs` would cascade to every metric, param, artifact and event.

Revision ID: 0004
Revises: 0003
"""

from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None

TABLES = ("runs", "artifacts", "jobs", "sweeps")


def upgrade() -> None:
    if op.get_bind().dialect.name != "sqlite":
        return
    for table in TABLES:
        with op.batch_alter_table(
            table, recreate="always", table_kwargs={"sqlite_autoincrement": True}
        ):
            pass


def downgrade() -> None:
    if op.get_bind().dialect.name != "sqlite":
        return
    for table in TABLES:
        with op.batch_alter_table(table, recreate="always"):
            pass
