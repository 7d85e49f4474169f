"""docs/benchmarks.md and the README's headline table are what scripts/bench/docs.py
makes of the committed runs/bench/*.json (a stale doc fails here), and a benchmark
file that cannot be read stops the generator with an error naming it. No ROS."""
from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GENERATOR = ROOT / 'scripts' / 'bench' / 'docs.py'
_spec = importlib.util.spec_from_file_location('bench_docs', GENERATOR)
_docs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_docs)
BEGIN, END = _docs.HEADLINE_BEGIN, _docs.HEADLINE_END


def generate(tmp: Path, bench_dir: Path, readme_text: str) -> subprocess.CompletedProcess:
    readme = tmp / 'README.md'
    readme.write_text(readme_text)
    return subprocess.run([sys.executable, str(GENERATOR), '--bench-dir', str(bench_dir),
                           '--out', str(tmp / 'benchmarks.md'), '--readme', str(readme)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)


def headline(text: str) -> str:
    i, j = text.index(BEGIN), text.index(END)
    return text[i:j + len(END)]


def _full_git_history() -> bool:
    r = subprocess.run(['git', 'rev-parse', '--is-shallow-repository'], cwd=ROOT,
                       capture_output=True, text=True)
    return r.returncode == 0 and r.stdout.strip() == 'false'


def test_committed_docs_are_what_the_generator_makes(tmp_path):
    if not _full_git_history():
        pytest.skip('a file without a date gets its git commit date, which a shallow clone '
                    'or a tree without git does not have')
    committed_readme = (ROOT / 'README.md').read_text()
    # The README with its headline block emptied: the generator must fill it back exactly.
    emptied = committed_readme.replace(headline(committed_readme), BEGIN + '\n' + END)
    assert emptied != committed_readme
    r = generate(tmp_path, ROOT / 'runs' / 'bench', emptied)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / 'README.md').read_text() == committed_readme, \
        'README.md headline table is stale: run ./scripts/bench.sh docs'
    assert (tmp_path / 'benchmarks.md').read_text() == (ROOT / 'docs' / 'benchmarks.md').read_text(), \
        'docs/benchmarks.md is stale: run ./scripts/bench.sh docs'


def test_every_committed_figure_file_has_a_section_with_its_date(tmp_path):
    text = (ROOT / 'docs' / 'benchmarks.md').read_text()
    for path in sorted((ROOT / 'runs' / 'bench').glob('*.json')):
        section = text.split(f'## {path.stem}\n', 1)
        assert len(section) == 2, f'no section for {path.name}'
        assert 'date: 20' in section[1].split('\n## ', 1)[0], f'{path.name}: section has no date'


def test_malformed_file_names_the_file_and_writes_nothing(tmp_path):
    bench = tmp_path / 'bench'
    bench.mkdir()
    shutil.copy(ROOT / 'runs' / 'bench' / 'ga.json', bench / 'ga.json')
    (bench / 'loop.json').write_text('{"results": {"separate": ')   # cut short
    out = tmp_path / 'out'
    out.mkdir()
    r = generate(out, bench, f'x\n{BEGIN}\n{END}\n')
    assert r.returncode == 1
    assert str(bench / 'loop.json') in r.stderr and 'JSON' in r.stderr
    assert 'Traceback' not in r.stderr
    assert not (out / 'benchmarks.md').exists()
    assert (out / 'README.md').read_text() == f'x\n{BEGIN}\n{END}\n'


def test_subset_and_unknown_files(tmp_path):
    bench = tmp_path / 'bench'
    bench.mkdir()
    (bench / 'graph.json').write_text(json.dumps(
        {'date_utc': '2031-01-02T03:04:05+00:00', 'cpus': 8, 'ratio': {'paper_case1': 0.9871}}))
    (bench / 'record.json').write_text(json.dumps(
        {'msgs_per_s': 19950.0, 'mb_per_s': 2.0, 'drops': 0, 'baseline_msgs_per_s': 20000.0,
         'baseline_drops': 0, 'target_msgs_per_s': 20000, 'cpus': 2}))
    out = tmp_path / 'out'
    out.mkdir()
    r = generate(out, bench, f'{BEGIN}\n{END}\n')
    assert r.returncode == 0, r.stderr
    md = (out / 'benchmarks.md').read_text()
    assert '## graph' in md and '`ratio.paper_case1` | 0.987' in md and '2031-01-02T03:04:05Z' in md
    assert '## record' in md and '19950 msgs/s' in md
    assert 'not in the file' in md.split('## record', 1)[1]     # record.json has no date
    readme = (out / 'README.md').read_text()
    assert 'recorder throughput' in readme and 'compensation ratio' not in readme


def test_missing_markers_is_a_clear_error(tmp_path):
    r = generate(tmp_path, ROOT / 'runs' / 'bench', '# no markers here\n')
    assert r.returncode == 1
    assert 'headline markers are missing' in r.stderr and 'README.md' in r.stderr
