"""cpf_agent.agents_host: the --ids syntax and its rejection of bad input."""
import pytest

from cpf_agent.agents_host import main, parse_ids


@pytest.mark.parametrize('text, ids', [('1', [1]), ('1,2,3', [1, 2, 3]), ('1-4', [1, 2, 3, 4]),
                                       ('2, 5-7,9', [2, 5, 6, 7, 9]), ('12-12', [12])])
def test_parse_ids(text, ids):
    assert parse_ids(text) == ids


@pytest.mark.parametrize('text, match', [('', 'empty entry'), ('1,,2', 'empty entry'), ('a', 'not an id'),
                                         ('0', '>= 1'), ('3-1', 'a <= b'), ('1-x', 'not an id'),
                                         ('1,2,1', 'twice'), ('1-3,2', 'twice')])
def test_parse_ids_rejects(text, match):
    with pytest.raises(ValueError, match=match):
        parse_ids(text)


def test_main_exits_2_on_bad_ids(capsys):
    assert main(['agents', '--ids', '2-1']) == 2
    assert 'a <= b' in capsys.readouterr().err
