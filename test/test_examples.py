"""The shipped example recordings are what scripts/make_examples.py makes, and the README's and
docs/offline.md's offline commands run as written on a fresh clone's files."""
import importlib.util
import os
from pathlib import Path
import re
import subprocess
import sys

import pytest

from grf_modal.ros.procs import ROOT


def test_the_example_recordings_are_remade_byte_for_byte(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'make_examples.py'),
                          str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    for name in ('split_belt.csv', 'trial.mot'):
        assert (tmp_path / name).read_bytes() == (ROOT / 'data' / 'examples' / name).read_bytes()


def section(doc: str, heading: str) -> str:
    return (ROOT / doc).read_text().split(heading, 1)[1].split('\n## ', 1)[0]


def commands(doc: str, heading: str) -> list[str]:
    """The grf-modal and scripts/ command lines of the bash blocks in a doc's section, without
    their comments and [optional] parts (a Dask cluster's lines left out)."""
    blocks = re.findall(r'```bash\n(.*?)```', section(doc, heading), re.S)
    lines = [x.split('  #')[0].strip() for block in blocks for x in block.splitlines()]
    return [re.sub(r'\s*\[[^\]]*\]', '', x) for x in lines
            if x.startswith(('grf-modal ', 'python scripts/')) and '--scheduler' not in x]


@pytest.mark.parametrize('doc,heading', [('README.md', '## Offline: `grf-modal`'),
                                         ('docs/offline.md', '## Large studies')])
def test_the_docs_offline_commands_run_as_written(tmp_path, doc, heading):
    """Each command line in turn, in a directory with the clone's data/, test/, bags/ and
    scripts/, then
    the section's python blocks (which read what the commands wrote)."""
    for name in ('data', 'test', 'bags', 'scripts'):
        os.symlink(ROOT / name, tmp_path / name)
    env = {**os.environ,
           'PATH': f'{Path(sys.executable).parent}{os.pathsep}{os.environ["PATH"]}'}
    lines = commands(doc, heading)
    assert len(lines) >= 2
    for line in lines:
        out = subprocess.run(['bash', '-c', line], cwd=tmp_path, env=env, capture_output=True,
                             text=True, timeout=600)
        assert out.returncode == 0, f'{line}\n{out.stderr[-2000:]}'
    code = '\n'.join(re.findall(r'```python\n(.*?)```', section(doc, heading), re.S))
    out = subprocess.run([sys.executable, '-c', code], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]


def _bench_docs():
    spec = importlib.util.spec_from_file_location('bench_docs', ROOT / 'scripts' / 'bench_docs.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_generated_blocks_are_pasted_by_the_script_at_a_commit_of_this_repository():
    """Every generated block of the README and docs/ names a command the script knows and the
    commit it ran at; in a full clone that commit is in this repository's history."""
    docs = _bench_docs()
    shallow = subprocess.run(['git', 'rev-parse', '--is-shallow-repository'], cwd=ROOT,
                             capture_output=True, text=True).stdout.strip() != 'false'
    installs = {name: 'python' for name in ('jit', 'pip')}
    blocks = [(p.name, m) for p in [ROOT / 'README.md', *(ROOT / 'docs').glob('*.md')]
              for m in docs.BLOCK.finditer(p.read_text())]
    assert len(blocks) >= 5
    for name, m in blocks:
        docs.command(m['what'], installs)                      # a known command, or SystemExit
        commit = re.match(r'At ([0-9a-f]{7,40})( with local changes)?:\n\n```text\n', m['body'])
        assert commit and m['body'].endswith('```\n'), (name, m['what'])
        if not shallow:
            assert subprocess.run(['git', 'cat-file', '-e', f'{commit[1]}^{{commit}}'],
                                  cwd=ROOT).returncode == 0, (name, m['what'], commit[1])


def test_the_script_rewrites_a_block_with_its_commands_output_and_nothing_else(
        tmp_path, monkeypatch):
    docs = _bench_docs()
    monkeypatch.setattr(docs, 'command', lambda what, installs: (
        [sys.executable, '-c', f'print("output of {what}")'], str.rstrip))
    doc = tmp_path / 'doc.md'
    doc.write_text('# Title\n\nprose\n<!-- generated: bench/x.py --n 3 -->\nold\n'
                   '<!-- end generated -->\nmore prose\n')
    assert docs.rewrite(doc, None, {}) == 1
    text = doc.read_text()
    assert text.startswith('# Title\n\nprose\n<!-- generated: bench/x.py --n 3 -->\nAt ')
    assert text.endswith(':\n\n```text\noutput of bench/x.py --n 3\n```\n'
                         '<!-- end generated -->\nmore prose\n')
