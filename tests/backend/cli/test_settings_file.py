"""`anycost serve` and `worker` read a `.env` file (README: "Environment variables, or a `.env`
file"): the file's values under the environment's, the command line's flags over both, another
file by ANYCOST_ENV_FILE, none when it is empty."""

from __future__ import annotations

from pathlib import Path

import pytest

from backend.cli import CliError
from backend.cli.settings import settings_from


@pytest.fixture
def workdir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A directory `anycost serve` starts in, with nothing ANYCOST_ in the environment."""
    monkeypatch.chdir(tmp_path)
    for var in ("ANYCOST_ENV_FILE", "ANYCOST_PORT", "ANYCOST_MAX_JOBS", "ANYCOST_API_TOKEN",
                "ANYCOST_DATABASE_URL", "ANYCOST_DATA_DIR"):  # fmt: skip
        monkeypatch.delenv(var, raising=False)
    return tmp_path


def test_a_dotenv_in_the_working_directory_is_read(workdir: Path) -> None:
    (workdir / ".env").write_text(
        "# secrets stay off the command line\nANYCOST_API_TOKEN=from-the-file\n"
        "ANYCOST_MAX_JOBS=3\nANYCOST_DATA_DIR=lab-data\nOTHER_TOOL_SETTING=ignored\n"
    )
    s = settings_from()
    assert s.api_token == "from-the-file" and s.max_jobs == 3
    assert s.data_dir == workdir / "lab-data" and (workdir / "lab-data" / "anycost.db").is_file()


def test_the_environment_wins_over_the_file_and_a_flag_over_both(
    workdir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (workdir / ".env").write_text("ANYCOST_MAX_JOBS=3\nANYCOST_PORT=8100\n")
    monkeypatch.setenv("ANYCOST_MAX_JOBS", "5")
    s = settings_from(port=8200)
    assert s.max_jobs == 5 and s.port == 8200


def test_another_file_by_name_or_none_at_all(
    workdir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (workdir / ".env").write_text("ANYCOST_MAX_JOBS=3\n")
    (workdir / "lab.env").write_text("ANYCOST_MAX_JOBS=7\n")
    monkeypatch.setenv("ANYCOST_ENV_FILE", str(workdir / "lab.env"))
    assert settings_from().max_jobs == 7
    monkeypatch.setenv("ANYCOST_ENV_FILE", "")
    assert settings_from().max_jobs != 3  # the default: .env is not read
    monkeypatch.setenv("ANYCOST_ENV_FILE", str(workdir / "missing.env"))
    assert settings_from().max_jobs != 3  # a file that is not there: nothing read, no error


def test_a_bad_value_in_the_file_is_one_line_naming_the_setting(workdir: Path) -> None:
    (workdir / ".env").write_text("ANYCOST_MAX_JOBS=many\n")
    with pytest.raises(CliError, match="max_jobs"):
        settings_from()
