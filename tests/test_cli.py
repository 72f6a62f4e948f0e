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
