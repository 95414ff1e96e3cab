"""The shipped example recordings are what scripts/make_examples.py makes, and the README's and
docs/offline.md's offline commands run as written on a fresh clone's files."""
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
    """The grf-modal command lines of the bash blocks in a doc's section, without their
    comments and [optional] parts (a Dask cluster's lines left out)."""
    blocks = re.findall(r'```bash\n(.*?)```', section(doc, heading), re.S)
    lines = [x.split('  #')[0].strip() for block in blocks for x in block.splitlines()]
    return [re.sub(r'\s*\[[^\]]*\]', '', x) for x in lines
            if x.startswith('grf-modal ') and '--scheduler' not in x]


@pytest.mark.parametrize('doc,heading', [('README.md', '## Offline: `grf-modal`'),
                                         ('docs/offline.md', '## Large studies')])
def test_the_docs_offline_commands_run_as_written(tmp_path, doc, heading):
    """Each command line in turn, in a directory with the clone's data/, test/ and bags/, then
    the section's python blocks (which read what the commands wrote)."""
    for name in ('data', 'test', 'bags'):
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
