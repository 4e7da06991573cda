"""SQLite: metrics and events ids never reused (AUTOINCREMENT)

The live stream follows these tables with an id cursor. Without AUTOINCREMENT SQLite hands the
largest id out again once its row is deleted (deleting the newest run), and the stream would skip
the points written next. PostgreSQL sequences never reuse ids: nothing to do there.

Revision ID: 0003
Revises: 0002
"""

from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None

TABLES = ("metrics", "events")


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
