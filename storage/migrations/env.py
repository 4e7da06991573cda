"""Alembic environment: runs migrations on the connection storage.migrate hands in (or the URL)."""

from alembic import context
from sqlalchemy import Connection, pool

from storage.db import make_engine
from storage.models import Base

config = context.config
target_metadata = Base.metadata


def run_migrations_online() -> None:
    connection = config.attributes.get("connection")
    if connection is not None:
        _run(connection)
        return
    url = config.get_main_option("sqlalchemy.url")
    if url is None:
        raise SystemExit("no sqlalchemy.url to migrate; use storage.migrate.upgrade(url)")
    engine = make_engine(url)
    engine.pool = pool.NullPool(engine.pool._creator)  # a one-off connection: no pool
    with engine.begin() as conn:
        _run(conn)


def _run(connection: Connection) -> None:
    # render_as_batch: SQLite cannot ALTER most things; batch mode rebuilds the table instead
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        render_as_batch=connection.dialect.name == "sqlite",
        compare_type=True,
    )
    with context.begin_transaction():
        context.run_migrations()


if context.is_offline_mode():
    raise SystemExit("offline migrations are not supported; use storage.migrate.upgrade(url)")
run_migrations_online()
