"""Phantom file loading and validation: every bad input is one PhantomError naming the field."""

from __future__ import annotations

import math

import pytest

from bicast_sim.phantom import PhantomError, PhantomSpec, load_phantom, phantom_from_dict
from bicast_sim.resources import data_path


def test_shipped_phantoms_load():
    tree = load_phantom(data_path("envs", "vascular_tree.toml"))
    y = load_phantom(data_path("envs", "y_junction.json"))
    assert isinstance(tree, PhantomSpec) and tree.source == "vascular_tree.toml"
    assert set(tree.targets) == {"A", "B", "C"}
    assert y.targets == {"A": "up", "B": "down"}
    assert y.vessels[1].width_start_mm == 3.0 and y.vessels[1].width_end_mm == 2.5
    assert y.vessels[1].points == ((14.0, 2.0),)
    assert y.vessels[0].width_start_mm == y.vessels[0].width_end_mm == 3.5


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_round_trip_same_spec(y_junction_dict, write_file, suffix):
    spec = load_phantom(write_file(y_junction_dict, suffix))
    ref = phantom_from_dict(y_junction_dict)
    assert spec.nodes == ref.nodes and spec.vessels == ref.vessels and spec.targets == ref.targets
    assert spec.source == f"phantom{suffix}"


def _set(path, value):
    def mutate(d):
        *head, last = path
        for key in head:
            d = d[key]
        d[last] = value

    return mutate


def _delete(path):
    def mutate(d):
        *head, last = path
        for key in head:
            d = d[key]
        del d[last]

    return mutate


def _append_vessel(vessel, nodes=None, targets=None):
    def mutate(d):
        d["nodes"].update(nodes or {})
        d["targets"].update(targets or {})
        d["vessels"].append(vessel)

    return mutate


# (id, mutation of the y-junction dict, substring the message must contain: the field)
BAD_CASES = [
    ("missing-start", _delete(["start"]), "phantom{s}: start: missing"),
    ("missing-vessels", _delete(["vessels"]), "vessels: missing"),
    ("missing-vessel-width", _delete(["vessels", 1, "width_mm"]), "vessels[1].width_mm: missing"),
    ("extra-key", _set(["colour"], "red"), "colour: unknown key"),
    ("extra-vessel-key", _set(["vessels", 2, "radius"], 1.0), "vessels[2].radius: unknown key"),
    ("name-type", _set(["name"], 3), "name:"),
    ("node-type", _set(["nodes", "fork"], "here"), "nodes.fork:"),
    ("node-arity", _set(["nodes", "fork"], [1.0, 2.0, 3.0]), "nodes.fork:"),
    ("node-bool", _set(["nodes", "root"], [True, 0.0]), "nodes.root[0]:"),
    ("node-nan", _set(["nodes", "up"], [18.0, math.nan]), "nodes.up[1]: expected a finite"),
    ("node-inf", _set(["nodes", "up"], [math.inf, 6.0]), "nodes.up[0]: expected a finite"),
    ("width-type", _set(["vessels", 0, "width_mm"], "3.5"), "vessels[0].width_mm:"),
    (
        "width-negative",
        _set(["vessels", 2, "width_mm"], -1.0),
        "vessels[2].width_mm: width must be > 0 mm, got -1.0",
    ),
    (
        "width-zero-taper",
        _set(["vessels", 1, "width_mm"], [3.0, 0.0]),
        "vessels[1].width_mm[1]: width must be > 0",
    ),
    (
        "width-inf",
        _set(["vessels", 2, "width_mm"], math.inf),
        "vessels[2].width_mm: width must be finite",
    ),
    (
        "width-nan",
        _set(["vessels", 2, "width_mm"], [math.nan, 2.0]),
        "vessels[2].width_mm[0]: width must be finite",
    ),
    ("width-arity", _set(["vessels", 2, "width_mm"], [3.0, 2.0, 1.0]), "vessels[2].width_mm:"),
    ("points-type", _set(["vessels", 1, "points"], 5), "vessels[1].points:"),
    ("point-nan", _set(["vessels", 1, "points"], [[14.0, math.nan]]), "vessels[1].points[0][1]:"),
    ("unknown-start", _set(["start"], "nowhere"), "start: unknown node 'nowhere'"),
    ("unknown-target-node", _set(["targets", "A"], "nowhere"), "targets.A: unknown node"),
    ("unknown-vessel-node", _set(["vessels", 2, "to"], "nowhere"), "vessels[2].to: unknown node"),
    (
        "target-is-start",
        _set(["targets", "A"], "root"),
        "targets.A: target node 'root' is the start",
    ),
    (
        "self-vessel",
        _set(["vessels", 2, "to"], "fork"),
        "vessels[2].to: vessel goes from node 'fork' to itself",
    ),
    (
        "duplicate-vessel",
        _append_vessel({"from": "down", "to": "fork", "width_mm": 2.0}),
        "vessels[3]: duplicate vessel",
    ),
    (
        "zero-length-segment",
        _set(["vessels", 1, "points"], [[10.0, 0.0]]),
        "vessels[1].points: zero-length",
    ),
    ("zero-length-vessel", _set(["nodes", "down"], [10.0, 0.0]), "vessels[2].to: zero-length"),
    (
        "cycle",
        _append_vessel({"from": "up", "to": "down", "width_mm": 2.0}),
        "vessels[3]: vessel 'up' → 'down' closes a cycle",
    ),
    (
        "unreachable-target",
        _append_vessel(
            {"from": "i1", "to": "i2", "width_mm": 1.0},
            nodes={"i1": [0.0, 20.0], "i2": [5.0, 20.0]},
            targets={"C": "i2"},
        ),
        "targets.C: target node 'i2' is not reachable",
    ),
    (
        "lumens-overlap",
        _append_vessel({"from": "down", "to": "x", "width_mm": 3.0}, nodes={"x": [5.0, -1.0]}),
        "vessels[3]: lumen of 'down' → 'x' overlaps the lumen of vessels[0]",
    ),
    (
        "self-crossing",
        _set(["vessels", 1, "points"], [[14.0, 2.0], [14.0, -2.0], [12.0, -2.0], [12.0, 3.0]]),
        "vessels[1].points: the vessel's centerline crosses itself",
    ),
    ("empty-vessels", _set(["vessels"], []), "vessels: expected a non-empty list"),
    ("empty-targets", _set(["targets"], {}), "targets: expected a non-empty"),
]


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize(
    ("mutate", "field"), [c[1:] for c in BAD_CASES], ids=[c[0] for c in BAD_CASES]
)
def test_bad_file_raises_phantom_error_naming_field(
    y_junction_dict, write_file, suffix, mutate, field
):
    mutate(y_junction_dict)
    path = write_file(y_junction_dict, suffix)
    with pytest.raises(PhantomError) as info:
        load_phantom(path)
    assert type(info.value) is PhantomError
    message = str(info.value)
    assert message.startswith(f"phantom{suffix}: ")
    assert field.format(s=suffix) in message


@pytest.mark.parametrize(
    ("mutate", "field"), [c[1:] for c in BAD_CASES], ids=[c[0] for c in BAD_CASES]
)
def test_bad_dict_raises_phantom_error(y_junction_dict, mutate, field):
    mutate(y_junction_dict)
    with pytest.raises(PhantomError, match=r"^<dict>: ") as info:
        phantom_from_dict(y_junction_dict)
    assert field.removeprefix("phantom{s}: ") in str(info.value)


@pytest.mark.parametrize(
    ("name", "text", "field"),
    [
        ("p.yaml", "name: x", "p.yaml: file: unknown phantom file suffix"),
        ("p.toml", "name = [unclosed", "p.toml: file: cannot parse TOML"),
        ("p.json", '{"name": ', "p.json: file: cannot parse JSON"),
        ("p.json", "[1, 2]", "p.json: <top level>: expected a table/object"),
        ("p.toml", b"\xff\xfe".decode("latin-1"), "p.toml: file: cannot parse"),
    ],
)
def test_unreadable_files(tmp_path, name, text, field):
    path = tmp_path / name
    path.write_text(text, encoding="latin-1")
    with pytest.raises(PhantomError) as info:
        load_phantom(path)
    assert field in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(PhantomError, match=r"missing\.toml: file: cannot read"):
        load_phantom(tmp_path / "missing.toml")


def test_not_a_mapping():
    with pytest.raises(PhantomError, match=r"<dict>: <top level>"):
        phantom_from_dict([1, 2, 3])
