"""The family registry: every entry resolves, every family has its CLI slice, the CLI is built from it."""

from __future__ import annotations

import importlib

import pytest
from typer.main import get_command

from airsurv_opt.cli import app
from airsurv_opt.errors import ParameterError
from airsurv_opt.families import FAMILIES, Family, family, register, resolve
from test_layering import LAYER_OF, part

COMMANDS = get_command(app).commands


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_every_reference_resolves_and_lies_below_the_registry(name):
    for ref in FAMILIES[name].references():
        assert resolve(ref) is not None, ref
        assert LAYER_OF[part(ref.partition(":")[0])] < LAYER_OF["families"], ref


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_every_family_has_its_cli_slice(name):
    fam = FAMILIES[name]
    cli = importlib.import_module(fam.cli_module)
    assert set(getattr(cli, "BENCHES", {})) == set(fam.benches)
    assert (getattr(cli, "CROSSVAL", None) is None) == (fam.crossval is None)
    if getattr(cli, "app", None) is not None:
        assert name in COMMANDS


def test_bench_and_crossval_commands_are_the_registry_s():
    assert set(COMMANDS["bench"].commands) == {b for f in FAMILIES.values() for b in f.benches}
    assert set(COMMANDS["crossval"].commands) == {n for n, f in FAMILIES.items() if f.crossval}


def test_methods_are_listed_for_every_solving_family():
    for fam in FAMILIES.values():
        if fam.solve:
            assert fam.method_names(), fam.name
    assert "bc" in family("op").method_names()


def test_unknown_and_duplicate_families_are_refused():
    with pytest.raises(ParameterError, match="^family: 'nope' is not one of"):
        family("nope")
    with pytest.raises(ParameterError, match="registered twice"):
        register(Family("op", "again", "-"))
