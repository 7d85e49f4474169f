"""The controller's settings table: rows of the one validation system (config.Field),
choice lists from the code that implements them, config/controller.yaml read strictly."""
import pytest

from hcs_common.config import ConfigError, Field
from hcs_common.executors import EXECUTORS
from hcs_controller import settings as S
from hcs_controller.feedforward import SOURCES
from hcs_controller.pid import ANTIWINDUP_STRATEGIES, DERIVATIVE_SOURCES


def test_rows_are_fields_with_a_kind_a_doc_and_a_scope():
    assert all(isinstance(s, Field) and s.name and s.doc and s.scope in ('law', 'node')
               for s in S.SETTINGS)
    assert len(S.BY_NAME) == len(S.SETTINGS)


def test_choice_lists_are_those_of_the_implementation():
    assert S.BY_NAME['antiwindup'].choices == ANTIWINDUP_STRATEGIES
    assert S.BY_NAME['derivative_on'].choices == DERIVATIVE_SOURCES
    assert S.BY_NAME['feedforward_source'].choices == SOURCES
    assert S.BY_NAME['executor'].choices == EXECUTORS
    assert S.BY_NAME['executor'].scope == 'node'


def test_the_shipped_yaml_holds_every_key():
    assert set(S.load_parameters()) == set(S.BY_NAME)


@pytest.mark.parametrize('edit,key,problem', [
    (('    kp: 0.1\n', '    kp: 0.1\n    kp_typo: 1.0\n'), 'controller.ros__parameters.kp_typo', 'unknown key'),
    (('    kp: 0.1\n', ''), 'controller.ros__parameters.kp', 'missing key'),
    (('    antiwindup: back_calculation\n', '    antiwindup: clamp\n'),
     'controller.ros__parameters.antiwindup', 'must be one of'),
    (('    kp: 0.1\n', '    kp: .nan\n'), 'controller.ros__parameters.kp', 'finite'),
])
def test_a_bad_controller_yaml_names_the_file_and_the_key(tmp_path, edit, key, problem):
    text = S.default_yaml_path().read_text()
    assert edit[0] in text
    bad = tmp_path / 'controller.yaml'
    bad.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(ConfigError) as e:
        S.load_parameters(bad)
    assert e.value.key == key and problem in e.value.problem and str(bad) in str(e.value)


def test_law_overrides_are_checked_by_the_same_fields():
    with pytest.raises(ConfigError) as e:
        S.merge_law_settings({'kp_typo': 1.0})
    assert e.value.key == 'kp_typo'
    with pytest.raises(ConfigError) as e:
        S.merge_law_settings({'kd': -1.0})
    assert e.value.key == 'kd' and 'must be >= 0.0' in str(e.value)
