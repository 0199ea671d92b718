"""The mutation bench's mutants (bench/mutation.py) still point at the code they mutate: each
mutant's ``old`` text occurs exactly once in its file of this tree (else ``make mutation``
stops at that mutant: a refactor moved the mutation point), and its ``new`` text differs and
still compiles. Fast: no mutant is run here (``make mutation`` does that)."""
from pathlib import Path

import pytest

from uav_prop_model.bench.mutation import MUTANTS

ROOT = Path(__file__).resolve().parents[1]


def test_mutant_names_unique_and_issue27_three_listed():
    names = [m.name for m in MUTANTS]
    assert len(set(names)) == len(names), names
    issue27 = [n for n in names if "issue 27" in n]
    assert len(issue27) == 3, issue27


@pytest.mark.parametrize("m", MUTANTS, ids=lambda m: m.name)
def test_mutation_point_occurs_once_and_mutant_compiles(m):
    path = ROOT / m.path
    assert path.is_file(), m.path
    text = path.read_text()
    assert text.count(m.old) == 1, (m.name, m.path, text.count(m.old))
    assert m.new != m.old
    compile(text.replace(m.old, m.new), str(path), "exec")   # a mutant, not a syntax error
