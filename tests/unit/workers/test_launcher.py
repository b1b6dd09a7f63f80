"""compose.yaml for local processes: interpolation, durations, dependencies, the repository's own file."""

from __future__ import annotations

import signal

import pytest

from tests.support.processes import REPO
from workers.launcher import LauncherError, load_compose, local_argv, parse_duration, start_order


@pytest.mark.parametrize("text, env, expected", [
    ("${A}", {"A": "1"}, "1"),
    ("${A:-d}", {}, "d"),
    ("${A:-d}", {"A": ""}, "d"),
    ("${A-d}", {"A": ""}, ""),
    ("${A-d}", {}, "d"),
    ("$A/x", {"A": "y"}, "y/x"),
    ("$$A", {"A": "y"}, "$A"),
    ("tcp/${HOST:-router}:7447", {}, "tcp/router:7447"),
])
def test_interpolation_is_docker_composes_from_the_given_environment(tmp_path, text, env, expected):
    compose = tmp_path / "compose.yaml"
    compose.write_text(f"services:\n  a:\n    image: x\n    command: ['{text}']\n    environment: {{E: '{text}'}}\n")
    spec = load_compose(compose, env)["a"]
    assert spec.command == [expected] and spec.environment["E"] == expected


def test_durations():
    assert parse_duration("1m30s", 0) == 90.0
    assert parse_duration("500ms", 0) == 0.5
    assert parse_duration(None, 7.0) == 7.0
    with pytest.raises(LauncherError):
        parse_duration("soon", 0)


def test_the_repository_compose_file_runs_locally():
    specs = load_compose(REPO / "compose.yaml", environ={})
    assert set(specs) >= {"router", "recorder", "demo"}
    assert start_order(specs, ["demo"]) == ["router", "recorder", "demo"]
    router, recorder = specs["router"], specs["recorder"]
    assert router.command[:2] == ["pushlab", "router"]
    assert router.command[-1] == "tcp/127.0.0.1:7447"  # the local default, never every interface
    assert recorder.environment["PUSHLAB_CONNECT"] == "tcp/127.0.0.1:7447"
    assert recorder.depends_on == {"router": "service_healthy"}
    assert recorder.healthcheck.test[:3] == ["CMD", "pushlab", "health"]
    assert recorder.stop_grace_period_s == 30.0 and recorder.stop_signal == signal.SIGTERM
    assert specs["demo"].restart == "no"
    assert not {"sim", "segmenter", "tracker"} & set(start_order(specs))  # a profile's services wait for it
    assert {"sim", "segmenter", "tracker"} <= set(start_order(specs, profiles=("sim",)))
    assert start_order(specs, ["sim"]) == ["router", "recorder", "sim"]  # named: starts whatever its profiles
    assert specs["sim"].environment["PUSHLAB_SIM_OBJECTS"] == "[food_box]"
    assert local_argv(["pushlab", "record"])[1:] == ["-m", "workers.cli", "record"]


def test_inconsistent_files_are_refused(tmp_path):
    compose = tmp_path / "compose.yaml"
    compose.write_text("services:\n  a:\n    image: x\n    command: [x]\n    depends_on: [b]\n")
    with pytest.raises(LauncherError, match="undefined service \"b\""):
        load_compose(compose, {})
    compose.write_text("services:\n  a:\n    image: x\n    command: [x]\n"
                       "    depends_on: {b: {condition: service_healthy}}\n  b:\n    image: x\n    command: [y]\n")
    with pytest.raises(LauncherError, match="no healthcheck"):
        load_compose(compose, {})
    compose.write_text("services:\n  a:\n    image: x\n    command: [x]\n    depends_on: [b]\n  b:\n    image: x\n"
                       "    command: [y]\n    depends_on: [a]\n")
    with pytest.raises(LauncherError, match="cycle"):
        load_compose(compose, {})
    compose.write_text("services:\n  a:\n    image: x\n")
    with pytest.raises(LauncherError, match="needs a command"):
        load_compose(compose, {})
    compose.write_text("services: {}\n")
    with pytest.raises(LauncherError, match="no services"):
        load_compose(compose, {})
    with pytest.raises(LauncherError, match="no such file"):
        load_compose(tmp_path / "missing.yaml", {})


def test_start_order_is_dependencies_first_and_refuses_cycles():
    from workers.launcher import ServiceSpec

    specs = {name: ServiceSpec(name, ["x"], depends_on={d: "service_started" for d in deps})
             for name, deps in {"a": ["b", "c"], "b": ["c"], "c": [], "d": []}.items()}
    assert start_order(specs, ["a"]) == ["c", "b", "a"]
    assert set(start_order(specs)) == {"a", "b", "c", "d"}
    specs["c"].depends_on = {"a": "service_started"}
    with pytest.raises(LauncherError, match="cycle"):
        start_order(specs, ["a"])
