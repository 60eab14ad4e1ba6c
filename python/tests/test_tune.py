"""decohere.tune: the Optuna study runs, resumes from its storage, computes seed 004's objective, and refuses
bad input with one line and exit status 2."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

optuna = pytest.importorskip("optuna")

PYTHON_DIR = Path(__file__).resolve().parents[1]
SOURCE_PACKAGE = PYTHON_DIR / "decohere"


def _import_decohere():
    """The installed decohere (with its compiled ``_native``) with this tree's ``tune`` module. Run from
    ``python/``, the source tree (which has no ``_native`` unless built in place) would shadow the installed
    package."""
    try:
        import decohere
    except ImportError:
        sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != str(PYTHON_DIR)]
        import decohere
    if str(SOURCE_PACKAGE) not in decohere.__path__:
        decohere.__path__.insert(0, str(SOURCE_PACKAGE))  # this tree's tune.py, even over an installed one
    return decohere


decohere = _import_decohere()
from decohere import tune  # noqa: E402

# The same for a child process, then ``python -m decohere.tune`` (runpy runs its ``__main__``).
_LAUNCH = f"""
import os, runpy, sys
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != {str(PYTHON_DIR)!r}]
import decohere
if {str(SOURCE_PACKAGE)!r} not in decohere.__path__:
    decohere.__path__.insert(0, {str(SOURCE_PACKAGE)!r})
sys.argv[0] = "decohere.tune"
runpy.run_module("decohere.tune", run_name="__main__", alter_sys=True)
"""

# A few seconds of the smallest preset: FrozenLake with seed 003's 13-unit MLP baseline.
TINY = ["--preset", "seed003-frozenlake-mlp", "--episodes", "6", "--seeds", "2", "--eval-episodes", "2",
        "--report-every", "3", "--sampler-seed", "0"]
NAME = "seed003-frozenlake-mlp-mean"


def run_cli(*args, cwd):
    return subprocess.run([sys.executable, "-c", _LAUNCH, *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


def finished(storage, name):
    study = optuna.load_study(study_name=name, storage=storage)
    states = [t.state for t in study.get_trials(deepcopy=False)]
    done = sum(s in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED) for s in states)
    return done, len(states), study


def test_study_runs_then_resumes_adding_only_the_missing_trials(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    first = run_cli(*TINY, "--trials", 3, "--storage", storage, "--out", tmp_path / "best.json", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    done, total, study = finished(storage, NAME)
    assert (done, total) == (3, 3)
    assert study.direction == optuna.study.StudyDirection.MAXIMIZE
    last = first.stdout.strip().splitlines()[-1]
    assert last.startswith("best trial ") and "value" in last and "params" in last, last
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["best"]["params"] == study.best_trial.params
    assert best["config"]["dqn"]["gamma"] == best["best"]["overrides"]["dqn"]["gamma"]
    for t in study.trials:  # intermediate reports every 3 episodes: steps 3 and 6
        assert sorted(t.intermediate_values) == [3, 6]
        assert len(t.user_attrs["seed_means"]) == 2

    second = run_cli(*TINY, "--trials", 5, "--storage", storage, cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    assert "3 finished trials, running 2 more" in second.stdout
    done, total, _ = finished(storage, NAME)
    assert (done, total) == (5, 5)

    # Already there: runs none (in this process, to keep the test short).
    kw = dict(episodes=6, seeds=2, eval_episodes=2, report_every=3, verbose=False)
    tune.run_study("seed003-frozenlake-mlp", 4, storage, **kw)
    assert finished(storage, NAME)[1] == 5

    # The study remembers its settings and will not mix trials of another budget.
    with pytest.raises(ValueError, match="created with episodes = 6, not 8"):
        tune.run_study("seed003-frozenlake-mlp", 6, storage, **{**kw, "episodes": 8})
    assert finished(storage, NAME)[1] == 5


def test_seed004_objective_on_known_numbers():
    r = [1.0, 2.0, 3.0, 4.0]  # mean 2.5, population std sqrt(1.25), min 1
    want = -2.5 + 0.5 * math.sqrt(1.25) - 0.1 * 1.0
    assert tune.seed004_value(r, 0.5, 0.1) == pytest.approx(want, abs=1e-12)
    assert tune.objective_value(r, "seed004", 0.5, 0.1) == pytest.approx(want, abs=1e-12)
    assert tune.seed004_value([7.0, 7.0], 2.0, 1.0) == pytest.approx(-14.0)
    assert tune.seed004_value([10.0], 0.0, 0.0) == -10.0
    assert tune.objective_value(r, "mean") == 2.5
    assert tune.direction("mean") == "maximize" and tune.direction("seed004") == "minimize"
    with pytest.raises(ValueError):
        tune.seed004_value([])


def test_seed004_study_minimises_and_reports_negated_returns():
    study = tune.run_study("seed003-frozenlake-mlp", 2, None, episodes=4, seeds=2, eval_episodes=2, report_every=2,
                           objective="seed004", lambda1=0.5, lambda2=0.1, sampler_seed=1, verbose=False)
    assert study.direction == optuna.study.StudyDirection.MINIMIZE
    for t in study.trials:
        assert t.state == optuna.trial.TrialState.COMPLETE
        assert t.value == pytest.approx(tune.seed004_value(t.user_attrs["seed_means"], 0.5, 0.1))
        assert all(v <= 0 for v in t.intermediate_values.values())  # −(FrozenLake returns ≥ 0)


def test_bad_preset_exits_2_with_one_line(tmp_path):
    r = run_cli("--preset", "no-such-preset", "--trials", 3, "--storage", f"sqlite:///{tmp_path / 's.db'}",
                cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert r.stderr.count("\n") == 1 and r.stderr.endswith("\n"), r.stderr
    assert r.stderr.startswith("python -m decohere.tune: error: preset 'no-such-preset' is not known"), r.stderr
    assert r.stdout == "" and not (tmp_path / "s.db").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (["--preset", "smoke", "--trials", "0"], "trials = 0"),
        (["--preset", "smoke", "--trials", "2", "--storage", "notaurl"], "notaurl"),
        (["--preset", "smoke", "--trials", "2", "--storage", "sqlite:////no/such/dir/s.db"], "cannot be opened"),
        (["--preset", "smoke", "--trials", "2", "--storage", "journal:/no/such/dir/s.log"], "existing directory"),
        (["--preset", "smoke", "--trials", "2", "--seeds", "0"], "seeds = 0"),
        (["--preset", "smoke", "--trials", "2", "--episodes", "-1"], "episodes = -1"),
        (["--preset", "smoke", "--trials", "2", "--objective", "median"], "median"),
        (["--preset", "smoke", "--trials", "two"], "two"),
        (["--preset", "smoke", "--trials", "2", "--env", "NoSuchEnv-v9"], "NoSuchEnv-v9"),
        (["--preset", "smoke", "--trials", "2", "--env", "FrozenLake-v1"], "discrete"),  # Gymnasium's: Discrete obs
        (["--preset", "smoke", "--trials", "2", "--lambda1", "nan"], "lambda1"),
        (["--trials", "2"], "--preset"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, args, words):
    if "--storage" not in args:
        args = args + ["--storage", f"sqlite:///{tmp_path / 's.db'}"]
    with pytest.raises(SystemExit) as e:
        tune.main(args)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "error:" in err and words in err, err


def test_python_functions_raise_one_line_value_errors():
    for kwargs in ({"preset": "nope", "trials": 1}, {"preset": "smoke", "trials": 0},
                   {"preset": "smoke", "trials": 1, "storage": "foo://x"},
                   {"preset": "smoke", "trials": 1, "objective": "max"},
                   {"preset": "smoke", "trials": 1, "lambda1": float("nan")}):
        with pytest.raises(ValueError) as e:
            tune.run_study(**kwargs, verbose=False)
        assert "\n" not in str(e.value), str(e.value)


def _paths(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))
        else:
            yield prefix + (k,)


def test_search_space_only_suggests_keys_the_preset_has():
    for name in decohere.presets():
        config = decohere.preset_config(name)
        study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
        trial = study.ask()
        overrides = tune.search_space(trial, config)
        assert list(overrides) == [config["algo"]], name
        assert trial.params, name
        for path in _paths(overrides):
            node = config
            for key in path:
                assert isinstance(node, dict) and key in node, (name, path)
                node = node[key]
            if path[-1] == "learning_rates":
                assert len(node) == len(overrides[config["algo"]]["adam"]["learning_rates"]), name


@pytest.mark.parametrize("preset", ["smoke", "seed003-cartpole-mlp", "seed002-a2c-mlp", "seed002-ppo-mlp",
                                    "pendulum-ppo", "seed002-reinforce-mlp"])
def test_suggested_overrides_build_agents_that_take_them(preset):
    from decohere.envs import DecohereEnv

    config = decohere.preset_config(preset)
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3))
    for _ in range(3):
        trial = study.ask()
        overrides = tune.search_space(trial, config)
        agent = decohere.Agent(DecohereEnv(config["env"]), preset=preset, config=overrides, seed=1000)
        got = agent.config[config["algo"]]
        for path in _paths(overrides[config["algo"]]):
            want, have = overrides[config["algo"]], got
            for key in path:
                want, have = want[key], have[key]
            assert have == want, (preset, path)
        study.tell(trial, 0.0)


def test_model_groups_match_the_compiled_models():
    shapes = {"vqc": {"layers": 1}, "softmax-pqc": {"layers": 1}, "hqc": {"layers": 1}, "mlp": {"hidden": [3]}}
    for kind, groups in tune.MODEL_GROUPS.items():
        model = decohere.Model({"kind": kind, **shapes[kind]}, 4, 2)
        assert tuple(g[0] for g in model.groups) == groups, kind


def test_tuning_seeds_are_apart_from_evaluation_seeds():
    assert tune.tuning_seeds(3) == [1000, 1001, 1002]
    assert tune.eval_env_seed(1000) != decohere.env_seed(1000)


def test_a_trial_at_the_presets_values_replays_decohere_train(tmp_path, capfd):
    """Tuning seed 0 is run seed 1000: with the preset's own values the trial's greedy mean is the one
    ``decohere train --seed 1000`` reports (same agent, training and evaluation streams)."""
    preset = "seed003-cartpole-mlp"
    trial = optuna.trial.FixedTrial({"lr": 0.001, "gamma": 0.99, "batch_size": 16, "target_every": 30,
                                     "epsilon_decay": 0.99, "double_dqn": False})
    value = tune.objective(trial, preset, episodes=30, seeds=1, eval_episodes=100, report_every=10)
    assert trial.user_attrs["overrides"]["dqn"]["gamma"] == 0.99
    decohere.cli("train", "--preset", preset, "--seed", "1000", "--episodes", "30", "--out", str(tmp_path / "run"))
    capfd.readouterr()
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["episodes_trained"] == 30
    assert value == pytest.approx(summary["eval"]["mean_return"], abs=1e-9)
