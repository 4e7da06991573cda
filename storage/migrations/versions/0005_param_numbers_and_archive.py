"""params.num (the filter language's numeric comparisons) and runs.archived_at (archive)

`params.alpha < 0.01` compares numbers, not text ('1e-05' < '0.01' as text is false), and
casting text in SQL differs per database (PostgreSQL raises on 'constrained', SQLite reads it as
0): each param row keeps its value as a number beside its text, filled here for existing rows
by the same function the store writes it with (storage.params.param_number).

Revision ID: 0005
Revises: 0004
"""

import sqlalchemy as sa
from alembic import op

from storage.params import param_number

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None

BATCH = 5000


def upgrade() -> None:
    op.add_column("params", sa.Column("num", sa.Float(), nullable=True))
    op.create_index("ix_params_key_num", "params", ["key", "num"])
    op.add_column("runs", sa.Column("archived_at", sa.DateTime(timezone=True), nullable=True))
    params = sa.table(
        "params", sa.column("run_id"), sa.column("key"), sa.column("value"), sa.column("num")
    )
    conn = op.get_bind()
    rows = conn.execute(sa.select(params.c.run_id, params.c.key, params.c.value)).all()
    numbers = [
        {"r": run_id, "k": key, "n": n}
        for run_id, key, value in rows
        if (n := param_number(value)) is not None
    ]
    update = (
        params.update()
        .where(params.c.run_id == sa.bindparam("r"), params.c.key == sa.bindparam("k"))
        .values(num=sa.bindparam("n"))
    )
    for i in range(0, len(numbers), BATCH):
        conn.execute(update, numbers[i : i + BATCH])


def downgrade() -> None:
    with op.batch_alter_table("runs", table_kwargs={"sqlite_autoincrement": True}) as runs:
        runs.drop_column("archived_at")
    op.drop_index("ix_params_key_num", table_name="params")
    with op.batch_alter_table("params") as p:
        p.drop_column("num")
