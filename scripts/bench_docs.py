"""Rewrite the generated blocks of the docs from the commands that make them.

A generated block is the output of one command, pasted by this script, never by hand::

    <!-- generated: bench/gc_pause.py -->
    ... (this script's output: the commit, then the command's output as a text block)
    <!-- end generated -->

The marker names a bench script with its arguments, run with this interpreter, or prefixed
with ``NAME:`` with the interpreter of another install given as ``--install NAME=PYTHON`` (such
as ``jit``, a pip install without the ahead-of-time kernels); ``{NAME}`` in the arguments
stands for that interpreter too. Or it is ``demo`` (``./demo.sh --rate 3``, of which the block
keeps an excerpt). Blocks are rewritten in place; the text around them is left as it is.

    python scripts/bench_docs.py [--only TEXT] [--install NAME=PYTHON ...] [FILE ...]
"""
import argparse
from pathlib import Path
import re
import shlex
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / 'README.md', ROOT / 'docs' / 'benchmarks.md']
BLOCK = re.compile(r'(<!-- generated: (?P<what>.+?) -->\n)(?P<body>.*?)(<!-- end generated -->)',
                   re.S)


def demo_excerpt(out: str) -> str:
    """Keep the demo's header, its first three stances, its first revision, its runner poles
    and its summary."""
    lines = [x for x in out.splitlines() if x.strip()]
    head = next(i for i, x in enumerate(lines) if x.startswith('stance '))
    rows = [x for x in lines[head + 1:] if re.match(r'\s+\d+\s', x)]
    revised = [x for x in rows if x.split()[-1] == '1'][:1]
    summary = lines[next(i for i, x in enumerate(lines)
                         if x.startswith(('runner, foot', 'per foot'))):]
    counters = [re.sub(r'(counters: [^,]+,).*?(, messages\[/stance/modes\].*)', r'\1 ...\2', x)
                for x in summary if x.startswith('counters:')]
    summary = [x for x in summary if not x.startswith('counters:')]
    return '\n'.join([lines[head], *rows[:3], '...', *revised, '...', *summary, *counters])


def command(what: str, installs: dict) -> tuple[list[str], callable]:
    """Give the command line of a marker and the excerpt of its output that the block keeps."""
    if what == 'demo':
        return [str(ROOT / 'demo.sh'), '--rate', '3'], demo_excerpt
    python = sys.executable
    name, sep, rest = what.partition(':')
    if sep and ' ' not in name:
        python, what = _install(installs, name, what), rest.strip()
    args = shlex.split(what)
    if not args[0].startswith('bench/') or not (ROOT / args[0]).is_file():
        raise SystemExit(f'bench_docs: "{what}" names no bench script')
    for name in re.findall(r'\{(\w+)\}', what):
        args = [a.replace(f'{{{name}}}', _install(installs, name, what)) for a in args]
    return [python, str(ROOT / args[0]), *args[1:]], str.rstrip


def _install(installs: dict, name: str, what: str) -> str:
    if name not in installs:
        raise SystemExit(f'bench_docs: "{what}" needs --install {name}=PYTHON')
    return installs[name]


def render(what: str, installs: dict) -> str:
    """Give the block's new body: the commit, then the command's output as a text block.

    "with local changes" says the code differed from the commit (the docs, which this script
    rewrites, do not count).
    """
    cmd, excerpt = command(what, installs)
    print(f'bench_docs: {what}', file=sys.stderr, flush=True)
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f'bench_docs: "{what}" failed ({out.returncode}):\n{out.stderr}')
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no', '--', '.',
                            ':!*.md'], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    at = f'{commit} with local changes' if dirty else commit
    return f'At {at}:\n\n```text\n{excerpt(out.stdout)}\n```\n'


def rewrite(path: Path, only: str | None, installs: dict) -> int:
    """Rewrite the blocks of path whose marker contains only (all without); how many."""
    text = path.read_text()
    done = 0

    def one(m):
        nonlocal done
        if only is not None and only not in m['what']:
            return m[0]
        done += 1
        return m[1] + render(m['what'], installs) + m[4]
    path.write_text(BLOCK.sub(one, text))
    return done


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('files', nargs='*', type=Path, default=FILES)
    ap.add_argument('--only', help='rewrite only the blocks whose marker contains this text')
    ap.add_argument('--install', action='append', default=[], metavar='NAME=PYTHON',
                    help="another install's python, for the blocks that name it")
    args = ap.parse_args()
    installs = dict(x.split('=', 1) for x in args.install)
    n = sum(rewrite(p, args.only, installs) for p in args.files)
    print(f'bench_docs: {n} block(s) rewritten', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
