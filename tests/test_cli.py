"""The one CLI: every stage is reachable and prints its help; unknown stages fail clearly."""
import pytest

from mango_jax import cli


@pytest.mark.parametrize("stage", sorted(cli.STAGES))
def test_every_stage_has_a_working_help(stage, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main([stage, "--help"])
    assert e.value.code == 0
    assert "usage" in capsys.readouterr().out.lower()


def test_unknown_stage(capsys):
    assert cli.main(["nonsense"]) == 2
    err = capsys.readouterr().err
    assert "unknown stage 'nonsense'" in err and "gaussians" in err


def _run(argv: list[str]) -> int:
    """The CLI's exit status, whether it returns it or exits with it (argparse errors)."""
    try:
        return cli.main(argv)
    except SystemExit as e:
        return e.code


@pytest.mark.parametrize("argv, key", [
    (["data", "data", "--config.nope=1"], "n_candidates"),
    (["data", "baseline", "--config.synth.n_iterations=5"], "n_iter"),
    (["gaussians", "fit", "contactdb+cube_small", "--config.render.sise=64"], "size"),
    (["pretrain", "train", "--config.encoder.kk=3"], "dim"),
    (["train", "--config.bogus=1"], "epochs"),
    (["eval", "run", "--config.n_per_objects=1"], "n_per_object"),
])
def test_unknown_config_key_lists_valid_keys_and_writes_nothing(argv, key, tmp_path, capsys):
    out = tmp_path / "out"
    flag = ["--workdir", str(out)] if argv[0] in ("pretrain", "train") else ["--out", str(out)]
    assert _run(argv + flag) == 2
    err = capsys.readouterr().err
    assert "unknown config key" in err and key in err
    assert not out.exists()


def test_config_values_are_type_checked(tmp_path, capsys):
    assert _run(["data", "data", "--config.n_candidates=many", "--out", str(tmp_path / "o")]) == 2
    assert "cannot read 'many'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_data_n_iter_override_carries_the_temperature_schedule():
    from mango_jax.dataset import cli as data_cli
    cfg = data_cli._config(data_cli.DataConfig, {"synth.n_iter": "600"})
    assert (cfg.synth.n_iter, cfg.synth.decay_every) == (600, 6)
    cfg = data_cli._config(data_cli.DataConfig, {"synth.n_iter": "600", "synth.decay_every": "2"})
    assert cfg.synth.decay_every == 2
    assert data_cli._config(data_cli.DataConfig, {}) == data_cli.DataConfig()
