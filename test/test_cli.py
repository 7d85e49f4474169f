"""`hcs`, the ros2-shaped command line, against one real running graph (plant, the
three CAN drivers, the controller; no tuner, no operator sequencer): every call is the
installed console script in its own process on the graph's ROS_DOMAIN_ID, as a user
runs it after `. scripts/env.sh`. Recordings are read back with rosbags."""
from __future__ import annotations

import json
import re
import subprocess
import time

import pytest
import yaml

from hcs_sim_tools.graph import install_prefix, repo_root, start_graph, wait_for
from hcs_sim_tools.graph_spec import hcs_graph

pytestmark = pytest.mark.graph
pytest.importorskip('rclpy')

HCS = install_prefix() / 'lib' / 'hcs_cli' / 'hcs'
STATUS = '/hcs/controller/status'
LOOP_RATE_HZ = 200.0   # config/controller.yaml loop_rate_hz


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    if not HCS.exists():
        pytest.fail(f'{HCS} not built; run ./scripts/setup.sh')
    spec = hcs_graph(tuner=False, operator=False, recorder=False)
    g = start_graph(spec, tmp_path_factory.mktemp('cli_graph'))
    yield g
    g.stop_all()
    g.domain.release()


def hcs(graph, *args, timeout_s: float = 90.0) -> subprocess.CompletedProcess:
    return subprocess.run([str(HCS), *map(str, args)], env=graph.env, capture_output=True,
                          text=True, timeout=timeout_s, cwd=str(repo_root()))


def one_line(res) -> str:
    """The stderr of a failed call: one line."""
    text = res.stderr.strip()
    assert text and '\n' not in text, f'expected one line on stderr, got: {res.stderr!r}'
    return text


def contract_topics() -> dict[str, tuple[str, str]]:
    """{topic: (type pkg/msg/Type, publisher)} of the table in docs/CONTRACTS.md."""
    text = (repo_root() / 'docs' / 'CONTRACTS.md').read_text()
    out = {}
    for m in re.finditer(r'^\| `(/[^`]+)` \| (\w+)/(\w+) \| (\w+)', text, re.M):
        out[m.group(1)] = (f'{m.group(2)}/msg/{m.group(3)}', m.group(4))
    assert len(out) >= 6, 'CONTRACTS.md topic table not found'
    return out


def status_field(graph, field: str) -> str:
    res = hcs(graph, 'topic', 'echo', STATUS, '--once', '--field', field, '--timeout', 30)
    assert res.returncode == 0, res.stderr
    return res.stdout.split('\n---')[0].strip()


def test_env_sh_puts_hcs_on_path():
    res = subprocess.run(['bash', '-c', '. scripts/env.sh >/dev/null && command -v hcs && hcs --help'],
                         cwd=str(repo_root()), capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[0] == str(HCS)


def test_help_of_every_verb_exits_0(capsys):
    from hcs_cli.completion import tree
    from hcs_cli.main import build_parser, main
    verbs = tree(build_parser())
    calls = [[v, '--help'] for v in verbs] + [[v, s, '--help'] for v, subs in verbs.items() for s in subs]
    assert len(calls) >= 25
    for argv in calls:
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0, argv
        assert 'usage:' in capsys.readouterr().out, argv


def test_topic_list_shows_the_contract_topics(graph):
    res = hcs(graph, 'topic', 'list', '-t')
    assert res.returncode == 0, res.stderr
    listed = dict(re.match(r'(\S+) \[(.*)\]', line).groups() for line in res.stdout.splitlines())
    expected = {t: typ for t, (typ, publisher) in contract_topics().items()
                if publisher.split()[0] != 'tuner'}   # no tuner in this graph
    missing = {t: typ for t, typ in expected.items() if listed.get(t) != typ}
    assert not missing, f'not listed with the contract type: {missing}; listed: {listed}'


def test_topic_hz_reports_the_loop_rate(graph):
    res = hcs(graph, 'topic', 'hz', STATUS, '--duration', 10)
    assert res.returncode == 0, res.stderr
    rates = [float(x) for x in re.findall(r'average rate: ([0-9.]+)', res.stdout)]
    assert rates, res.stdout
    last = rates[-1]
    window = int(re.findall(r'window: (\d+)', res.stdout)[-1])
    print(f'hcs topic hz {STATUS}: {last:.3f} Hz over {window} messages '
          f'(configured {LOOP_RATE_HZ:g} Hz, {100 * (last / LOOP_RATE_HZ - 1):+.2f} %)')
    assert window > 500
    # loose: a wrong clock, a lost half or a doubled count fails; the 5 % target is reported
    assert 0.8 * LOOP_RATE_HZ < last < 1.2 * LOOP_RATE_HZ


def test_param_set_nan_is_rejected_with_the_reason_and_gains_kept(graph):
    def gains():
        out = {}
        for k in ('kp', 'ki', 'kd'):
            res = hcs(graph, 'param', 'get', 'controller', k)
            assert res.returncode == 0, res.stderr
            out[k] = float(res.stdout.strip().rsplit(' ', 1)[-1])
        return out
    before = gains()
    revision = int(status_field(graph, 'gains_revision'))
    res = hcs(graph, 'param', 'set', 'controller', 'kp', 'nan')
    assert res.returncode == 1, (res.stdout, res.stderr)
    reason = one_line(res)
    print(f'hcs param set controller kp nan -> exit 1: {reason}')
    assert 'kp' in reason and 'nan' in reason.lower()
    assert gains() == before
    assert float(status_field(graph, 'kp')) == before['kp']
    assert int(status_field(graph, 'gains_revision')) == revision
    # an accepted set does change the gain (so "unchanged" above means something)
    new_kp = round(before['kp'] * 1.1 + 0.01, 4)
    res = hcs(graph, 'param', 'set', 'controller', 'kp', new_kp)
    assert res.returncode == 0, res.stderr
    assert gains()['kp'] == new_kp
    dump = yaml.safe_load(hcs(graph, 'param', 'dump', 'controller').stdout)
    assert dump['/controller']['ros__parameters']['kp'] == new_kp
    assert hcs(graph, 'param', 'set', 'controller', 'kp', before['kp']).returncode == 0


def test_mode_hold_puts_the_controller_in_hold(graph):
    refused = hcs(graph, 'mode', 'compensate')      # from IDLE: refused by the controller
    assert refused.returncode == 1, refused.stdout
    assert 'COMPENSATING' in one_line(refused)
    res = hcs(graph, 'mode', 'hold')
    assert res.returncode == 0, res.stderr
    assert 'HOLD' in res.stdout
    assert status_field(graph, 'mode') == 'HOLD'
    res = hcs(graph, 'mode', 'reset')
    assert res.returncode == 0, res.stderr
    assert status_field(graph, 'mode') == 'IDLE'


def test_bag_record_then_info_matches_an_independent_reader(graph, tmp_path):
    from rosbags.highlevel import AnyReader
    out = tmp_path / 'rec'
    rec = graph.start_python('hcs_bag_record', ['-m', 'hcs_cli.main', 'bag', 'record',
                                                STATUS, '/diagnostics', '/hcs/mru/motion',
                                                '-o', str(out)])
    mcap = out / 'run.mcap'
    wait_for(lambda: mcap.exists() and mcap.stat().st_size > 50_000, 90, what=f'{mcap} growing')
    assert rec.stop(15.0) == 0, rec.log_text()
    res = hcs(graph, 'bag', 'info', out)
    assert res.returncode == 0, res.stderr
    print(res.stdout)
    counts = {m.group(1): (m.group(2), int(m.group(3))) for m in re.finditer(
        r'Topic: (\S+) \| Type: (\S+) \| Count: (\d+) \| Serialization Format: cdr', res.stdout)}
    with AnyReader([mcap]) as reader:
        independent = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        start_ns = reader.start_time
        total = reader.message_count
    assert counts == independent
    assert set(counts) == {STATUS, '/diagnostics', '/hcs/mru/motion'}
    assert counts[STATUS][1] > 100
    assert re.search(rf'^Messages:\s+{total}$', res.stdout, re.M)
    assert re.search(r'^Storage id:\s+mcap$', res.stdout, re.M)
    s, ns = divmod(start_ns, 1_000_000_000)
    assert f'({s}.{ns:09d})' in res.stdout
    assert hcs(graph, 'bag', 'record', STATUS, '-o', out).returncode == 2   # never overwritten
    # and the run's summary.json (hcs bag report) counts the same messages per topic
    rep = hcs(graph, 'bag', 'report', mcap, '--out', tmp_path / 'report', '--no-png', '--no-html')
    assert rep.returncode == 0, rep.stderr
    summary = json.loads((tmp_path / 'report' / 'summary.json').read_text())
    assert {t: n for t, (_, n) in counts.items()} == \
        {t: n for t, n in summary['message_counts'].items() if n}, summary['message_counts']


def test_unknown_names_exit_2_with_one_line(graph):
    for args, word in ((('topic', 'echo', '/hcs/no_such_topic'), 'unknown topic'),
                       (('topic', 'hz', 'no_such_topic'), 'unknown topic'),
                       (('node', 'info', '/no_such_node'), 'unknown node'),
                       (('param', 'get', 'no_such_node', 'kp'), 'unknown node'),
                       (('param', 'get', 'controller', 'no_such_param'), 'unknown parameter'),
                       (('param', 'set', 'controller', 'no_such_param', '1'), 'unknown parameter'),
                       (('run', 'hcs_controller', 'no_such_exe'), 'no executable'),
                       (('run', 'no_such_pkg', 'x'), 'unknown package')):
        t0 = time.monotonic()
        res = hcs(graph, *args)
        assert res.returncode == 2, (args, res.stdout, res.stderr)
        assert word in one_line(res), (args, res.stderr)
        print(f'hcs {" ".join(args)} -> 2 in {time.monotonic() - t0:.1f} s: {res.stderr.strip()[:100]}')


def test_malformed_values_name_the_field(graph):
    res = hcs(graph, 'param', 'set', 'controller', 'kp', 'abc')
    assert res.returncode == 2 and 'kp' in one_line(res)
    res = hcs(graph, 'topic', 'pub', '/hcs/cli_test', 'hcs_msgs/msg/EStop', '{active: maybe}', '--once')
    assert res.returncode == 2 and 'active' in one_line(res), res.stderr
    res = hcs(graph, 'service', 'call', '/hcs/controller/set_mode', 'hcs_msgs/srv/SetMode', '{mdoe: HOLD}')
    assert res.returncode == 2 and 'mdoe' in one_line(res), res.stderr
    res = hcs(graph, 'topic', 'pub', '/hcs/cli_test', 'std_msgs/msg/Header', '{stamp: {sec: 1.5}}', '--once')
    assert res.returncode == 2 and 'stamp.sec' in one_line(res), res.stderr
