"""Shared fixtures: short scenarios keep the Python suite fast."""

import pytest

import cdrl
import cdrl.agents
from cdrl import scenarios


@pytest.fixture(autouse=True)
def package_trainers_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """The package's tests see the package's trainers only: collecting experiments/tests imports
    ``experiments``, which registers its trainers (``cdrl.agents.register``) and so would add
    them to the ``--algo`` lists and option defaults these tests read. A trainer a test
    registers is gone after it."""
    monkeypatch.setattr(cdrl.agents, "_REGISTERED", {})


@pytest.fixture(autouse=True)
def sb3_logs_under_pytests_temp(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """SB3 used directly, as the README and the tutorials show it, makes an ``SB3-<date>``
    folder in the system's temp directory at every ``learn()`` (its default logger, unless
    ``SB3_LOGDIR`` names another): the tests' go under pytest's own temp directory, which
    pytest prunes, instead of piling up in /tmp. Subprocesses inherit it."""
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path_factory.getbasetemp() / "sb3-logs"))


@pytest.fixture
def short_train() -> cdrl.Scenario:
    """The train scenario with 50-slot episodes."""
    return scenarios.load("train", time={"episode_slots": 50})


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Groups the tests for pytest-xdist's ``loadgroup`` (pyproject.toml) and puts the long
    groups first.

    Each test file is one group, run on one worker, so that a module's fixtures and caches are
    computed once; ``test_shipped_agents`` is one group per shipped method (its cache holds each
    method's evaluations, and the baselines' are cheap to compute on both workers). The tests
    marked ``ray`` are one group: two local Ray clusters on a 2-core host starve each other
    (the dataset shards took 12 s beside a pytest worker and 104 s beside another cluster). The
    scheduler hands out groups in collection order, so the groups holding a ``slow`` test, then
    the shipped methods, go first: a long group started last would run alone on one worker while
    the other sits idle.
    """
    rank: dict[str, int] = {}
    group_of: dict[str, str] = {}
    for item in items:
        group = item.path.stem
        method = getattr(item, "callspec", None) and item.callspec.params.get("method")
        if item.get_closest_marker("ray"):
            group = "ray"
        elif group == "test_shipped_agents" and method:
            # (no brackets: xdist reads a group after the last "]" of a parametrized id)
            group = f"{group}:{method}"
        item.add_marker(pytest.mark.xdist_group(group))
        group_of[item.nodeid] = group
        first = 0 if item.get_closest_marker("slow") else 1 if group.startswith("test_shipped_agents:") else 2
        rank[group] = min(rank.get(group, first), first)
    items.sort(key=lambda item: rank[group_of[item.nodeid]])
