"""The settings of a command that opens the database (`serve`, `worker`): a `.env` file's
(backend/settings.py `env_file`), the environment's (ANYCOST_*) laid over them, the command line's
flags over both, and the schema migrated."""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError

from backend.cli import CliError
from backend.settings import Settings, env_file


def settings_from(**flags: Any) -> Settings:
    """Settings with the given flags (None: not given), the data dir made and the database
    migrated to the current schema; CliError (one line) for a bad value or an unusable database."""
    from storage import migrate

    try:
        given = {k: v for k, v in flags.items() if v is not None}
        settings = Settings(_env_file=env_file(), **given)
    except ValidationError as e:
        err = e.errors()[0]
        raise CliError(f"invalid setting {'.'.join(map(str, err['loc']))}: {err['msg']}") from None
    try:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        migrate.upgrade(settings.database_url)
    except Exception as e:  # any failure here is a bad URL or path: one line
        first = (str(e).strip() or type(e).__name__).splitlines()[0]
        raise CliError(f"cannot open the database {settings.database_url}: {first}") from None
    return settings
