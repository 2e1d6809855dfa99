"""The MISRA C:2012 gate (.ci/misra): it passes on the tree, and it fails on a finding without a deviation
record and on a changed CasADi file, naming the rule, the file and the line."""

import shutil
import subprocess
import sys

import pytest

from pcs.paths import project_root

pytestmark = pytest.mark.skipif(shutil.which("cppcheck") is None, reason="cppcheck is needed (run.sh installs it)")


@pytest.fixture
def tree(tmp_path):
    root = project_root()
    (tmp_path / ".ci").mkdir()
    shutil.copy(root / ".ci" / "misra", tmp_path / ".ci" / "misra")
    shutil.copytree(root / "c_generated", tmp_path / "c_generated")
    (tmp_path / "docs").mkdir()
    shutil.copy(root / "docs" / "reliability.md", tmp_path / "docs" / "reliability.md")
    return tmp_path


def _gate(tree):
    return subprocess.run([sys.executable, str(tree / ".ci" / "misra")], capture_output=True, text=True)


def test_gate_passes_on_the_tree(tree):
    r = _gate(tree)
    assert r.returncode == 0, r.stderr
    assert "every one under a deviation record" in r.stdout


def test_gate_fails_on_an_unrecorded_finding(tree):
    src = tree / "c_generated" / "src" / "pcs_common.c"
    text = src.read_text()
    lines = text.count("\n")
    src.write_text(text + "int pcs_misra_probe(int x);\nint pcs_misra_probe(int x)\n{\n    if (x) {\n"
                   "        return 1;\n    }\n    return 0;\n}\n")
    r = _gate(tree)
    assert r.returncode == 1
    assert "rule 14.4 in src/pcs_common.c: 1 finding(s), recorded none" in r.stderr
    assert f"c_generated/src/pcs_common.c:{lines + 4}" in r.stderr


def test_gate_fails_when_the_generated_file_changed(tree):
    f = tree / "c_generated" / "src" / "pcs_nlp_funcs.c"
    f.write_text(f.read_text() + "/* changed */\n")
    r = _gate(tree)
    assert r.returncode == 1 and "run `.ci/misra --generated`" in r.stderr


def test_gate_fails_when_a_file_is_not_analysed(tree):
    src = tree / "c_generated" / "src" / "pcs_fields.c"
    src.write_text(src.read_text() + "\nint broken( {\n")
    r = _gate(tree)
    assert r.returncode == 1 and "misra:" in r.stderr
