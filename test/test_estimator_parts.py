"""The estimator is made of parts that talk through their public interface (issue 26, item 2):
no module of estimation/ reads or writes ``x._name`` where ``x`` is not ``self`` or ``cls``
(a part's private state is its own), and EstimatorProcessor is composed, not mixed in."""
import ast
from pathlib import Path

from uav_prop_model.estimation import EstimatorProcessor

ESTIMATION = Path(__file__).resolve().parents[1] / "src/uav_prop_model/uav_prop_model/estimation"


def foreign_private_reads(source: str) -> list[tuple[int, str]]:
    """(line, text) of every ``x._name`` (not a dunder) whose ``x`` is not self/cls."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Attribute):
            continue
        name = node.attr
        if not name.startswith("_") or (name.startswith("__") and name.endswith("__")):
            continue
        if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
            continue
        found.append((node.lineno, ast.unparse(node)))
    return found


def test_no_part_reads_another_parts_private_attributes():
    bad = [f"{p.name}:{line} {text}" for p in sorted(ESTIMATION.glob("*.py"))
           for line, text in foreign_private_reads(p.read_text())]
    assert not bad, "private attributes read from outside their part:\n  " + "\n  ".join(bad)


def test_the_check_sees_a_foreign_read():
    src = "class A:\n    def f(self, other):\n        return self._x + other._y + self.b._z\n"
    assert sorted(t for _, t in foreign_private_reads(src)) == ["other._y", "self.b._z"]


def test_estimator_is_composed_not_mixed_in():
    assert EstimatorProcessor.__bases__ == (object,)
    proc = EstimatorProcessor({"initial_soc": 0.9})
    for part in ("inputs", "faults", "filter", "forecast", "outputs", "state"):
        assert getattr(proc, part) is not None
