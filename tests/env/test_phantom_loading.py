"""Phantom files are built once per process and rebuilt when the file changes
(``env.tasks.load_phantom``)."""

import shutil

import pytest

from bicast_sim.env.tasks import load_phantom, resolve_task
from bicast_sim.phantom import Phantom
from bicast_sim.phantom.spec import PhantomError
from bicast_sim.resources import data_path


def test_the_same_file_gives_the_same_phantom_until_it_changes(tmp_path):
    path = tmp_path / "tree.toml"
    shutil.copy(data_path("envs", "vascular_tree.toml"), path)
    first = load_phantom(path)
    assert load_phantom(str(path)) is first
    assert resolve_task("A", path).phantom is first
    text = path.read_text()
    assert 'name = "' in text
    path.write_text(text.replace('name = "', 'name = "changed-', 1))
    changed = load_phantom(path)
    assert changed is not first and changed.spec.name.startswith("changed-")
    assert load_phantom(None) is load_phantom(data_path("envs", "vascular_tree.toml"))
    phantom = Phantom.from_file(path)
    assert load_phantom(phantom) is phantom


def test_a_broken_file_is_refused_every_time(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = ")
    for _ in range(2):
        with pytest.raises(PhantomError):
            load_phantom(path)
    with pytest.raises(PhantomError):
        load_phantom(tmp_path / "missing.toml")
