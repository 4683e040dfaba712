"""interfaces_doc/topics.md must list exactly the topics and types of the contract."""
import re
from pathlib import Path

from hydro_sync_nodes import contract

DOC = Path(__file__).resolve().parents[1] / 'interfaces_doc' / 'topics.md'


def _documented_topics() -> dict[str, str]:
    text = DOC.read_text()
    table = text.split('<!-- topics:begin -->')[1].split('<!-- topics:end -->')[0]
    rows = re.findall(r'^\|\s*`([^`]+)`\s*\|\s*`([^`]+)`\s*\|', table, flags=re.M)
    return dict(rows)


def test_topic_table_matches_contract():
    expected = {contract.TOPIC_REFERENCE: contract.MSG_JOINT_TRAJECTORY}
    for leaf, (msgtype, _) in contract.FOLLOWER_LEAVES.items():
        expected[f'/arm_<i>/{leaf}'] = msgtype
    expected[contract.TOPIC_VIZ] = contract.MSG_MARKER_ARRAY
    assert _documented_topics() == expected
    assert set(contract.run_topics(1, actuators=True)) == {t.replace('<i>', '1') for t in expected}
    assert set(contract.run_topics(1)) == {t.replace('<i>', '1') for t in expected} - {'/arm_1/actuator_states'}


def test_every_topic_has_a_field_section():
    text = DOC.read_text()
    for topic in _documented_topics():
        assert f'### `{topic}`' in text, topic
    assert f"### `{contract.TOPIC_DIAGNOSTICS}` ({contract.MSG_DIAGNOSTIC_ARRAY})" in text
