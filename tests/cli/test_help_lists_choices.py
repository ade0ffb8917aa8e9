"""Every verb's --help lists every choice it takes, from the registries the code uses (so the
two cannot drift), and every command that runs a controller defaults to the same one."""
from __future__ import annotations

import pytest

from monopod import cli
from monopod.controllers import CONTROLLERS, DEFAULT_CONTROLLER
from monopod.formats import ANIMATION_FORMATS
from monopod.ocp import GUESSES, OBJECTIVES
from monopod.params import TERRAIN_PRESETS
from monopod.reproduce.runner import FIGURES
from monopod.sweep import keys, parse_study

COMPLIANT = tuple(p for p in TERRAIN_PRESETS if p != "rigid")

CHOICES = {
    "simulate": (*CONTROLLERS, *TERRAIN_PRESETS, *ANIMATION_FORMATS),
    "stability": (*CONTROLLERS, *COMPLIANT),
    "optimize": (*OBJECTIVES, *GUESSES, *ANIMATION_FORMATS),
    "animate": ANIMATION_FORMATS,
    "reproduce": FIGURES,
    "sweep": (*keys.KINDS, *CONTROLLERS, *OBJECTIVES, *TERRAIN_PRESETS, *keys.POINT_KEYS),
}
"""The choices of each verb, from the registries: controllers, terrain presets, animation
formats, OCP objectives and guesses (routes), figures, study kinds and keys."""


def _help(verb: str, capsys) -> str:
    with pytest.raises(SystemExit) as done:
        cli.main([verb, "--help"])
    assert done.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("verb", CHOICES)
def test_help_lists_every_choice_the_verb_takes(verb, capsys):
    text = _help(verb, capsys)
    missing = [name for name in CHOICES[verb] if name not in text]
    assert not missing, f"monopod {verb} --help does not list {missing}"


def test_sweep_help_lists_each_kind_with_its_keys(capsys):
    lines = _help("sweep", capsys).splitlines()
    for kind, kind_keys in keys.KIND_KEYS.items():
        start = next(i for i, line in enumerate(lines) if line.startswith(f"  {kind} "))
        block = " ".join(lines[start:start + 3])
        assert all(key in block for key in kind_keys), kind


@pytest.mark.parametrize("verb", ["simulate", "stability"])
def test_every_verb_that_runs_a_controller_defaults_to_the_same_one(verb, capsys):
    assert cli.build_parser().parse_args([verb]).controller == DEFAULT_CONTROLLER
    assert f"(default: {DEFAULT_CONTROLLER})" in " ".join(_help(verb, capsys).split())


def test_a_simulate_study_without_controller_runs_the_default():
    study = parse_study('[study]\nname="d"\nkind="simulate"\nduration=1.0\n'
                        '[fixed]\nkg=1e5\nh_des=0.33\n[grid]\nxdot_des=[0.3, 0.6]\n')
    assert [p["controller"] for p in study.points] == [DEFAULT_CONTROLLER] * 2
    named = parse_study('[study]\nname="d"\nkind="simulate"\nduration=1.0\n[fixed]\n'
                        f'kg=1e5\nh_des=0.33\ncontroller="{DEFAULT_CONTROLLER}"\n'
                        '[grid]\nxdot_des=[0.3, 0.6]\n')
    assert named.keys == study.keys      # the same points, the same results on resume
    assert DEFAULT_CONTROLLER in keys.POINT_KEYS["controller"]


def test_the_guess_type_takes_the_same_names_as_the_solver():
    from monopod.cli.common import guess_arg
    assert all(guess_arg(name) == name for name in GUESSES)
