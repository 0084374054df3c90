"""The shipped skills' recipes (skillblender/recipes.py, `sb-recipe`): every stage's settings train,
a stopped recipe continues where it stopped, and its end is the export as shipped."""

import dataclasses
import json

import pytest
from skillblender import recipes
from skillblender.recipes import RECIPES, export_command, stage_commands

SMALL = ["--num-envs", "4", "--threads", "1", "--torch-threads", "1", "--set", "eval.interval=0"]


def shrunk(recipe):
    """The recipe with each stage a few iterations long (enough to average), checkpoints every iteration."""
    per_stage = max(2, recipe.average)
    stages = tuple(dataclasses.replace(s, until=per_stage * (i + 1)) for i, s in enumerate(recipe.stages))
    return dataclasses.replace(recipe, stages=stages, base=("--set", "save_interval=1"))


@pytest.mark.slow
@pytest.mark.parametrize("skill", sorted(RECIPES))
def test_every_stage_of_a_shipped_skills_recipe_trains_and_ends_in_its_export(tmp_path, skill):
    recipe, out = shrunk(RECIPES[skill]), tmp_path / "run"
    commands = stage_commands(recipe, out, 0, SMALL)
    assert len(commands) == len(recipe.stages)
    recipes.run(commands[:1], ["export", str(out), "--to", str(tmp_path / "first"), "--from-checkpoint"])
    # Stopped after the first stage: the rest continues from it, each stage's settings recorded.
    rest = stage_commands(recipe, out, recipe.stages[0].until, SMALL)
    assert rest == commands[1:]
    recipes.run(rest, export_command(recipe, out, tmp_path / "shipped"))
    config = json.loads((out / "config.json").read_text())
    assert [s.get("ended_iteration") for s in config["sessions"]] == [s.until - 1 for s in recipe.stages]
    last = dict(p.split("=", 1) for p in recipe.stages[-1].flags[recipe.stages[-1].flags.index("--env") + 1 :: 2])
    for key, value in last.items():
        assert config["train"]["env_overrides"][key] == pytest.approx(float(value)), key
    meta = json.loads((tmp_path / "shipped" / "policy.json").read_text())
    assert meta["env"] == skill and meta["training"]["iterations"] == recipe.stages[-1].until
    if recipe.average > 1:
        assert len(meta["averaged_iterations"]) == recipe.average


def test_the_stages_are_ordered_and_a_finished_stage_is_not_rerun(tmp_path):
    for recipe in RECIPES.values():
        ends = [s.until for s in recipe.stages]
        assert ends == sorted(set(ends)), recipe.skill
        assert stage_commands(recipe, tmp_path, ends[-1], []) == []
        middle = stage_commands(recipe, tmp_path, ends[0] + 1, [])
        more = middle[0][middle[0].index("--iterations") + 1]
        assert len(middle) == len(ends) - 1 and more == str(ends[1] - ends[0] - 1)


def test_an_unknown_skill_is_one_line(capsys):
    with pytest.raises(SystemExit) as e:
        recipes.main(["h1_squatting", "--out", "x"])
    assert e.value.code == 2 and "no recipe for 'h1_squatting'" in capsys.readouterr().err
