"""Hand files written by an attacker: no code runs, nothing outside is read, limits hold.

Each class of attack of issue 9 (items 1 and 3, and mesh paths) with variants of our own:
code execution through ``${...}`` (comprehensions, lambdas, attributes, string building,
expression text that only exists at run time), xacro's file and environment functions,
``$(...)`` commands, includes built or computed at run time, includes and meshes leaving the
hand's folder, sizes (exponents, repetition, macro explosions), and files that are not regular
files or are too large. Every failure is a :class:`HandDescriptionError` whose problems name the
file (and the line where there is one); no marker file is written; no secret is shown.
"""

from __future__ import annotations

import builtins
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from underact.description import load_hand
from underact.description._xacro_expr import ExpressionError, evaluate, parse_expression
from underact.errors import HandDescriptionError, Problem

pytest.importorskip("xacrodoc")

XACRO_NS = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'
SECRET = "SECRET-7f3a9c-CONTENT"
ROOT = Path(__file__).resolve().parents[1]
HANDS = ROOT / "hands"
#: FIFOs and /dev/zero.
POSIX_ONLY = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs and /dev/zero")


@pytest.fixture
def secret(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A secret file outside the hand's folder, and the same secret in the environment."""
    outside = tmp_path / "outside"
    outside.mkdir()
    path = outside / "secret.xacro"
    path.write_text(f'<robot {XACRO_NS}><link name="{SECRET}"/></robot>\n')
    monkeypatch.setenv("UNDERACT_TEST_SECRET", SECRET)
    return path


@pytest.fixture
def hand_dir(tmp_path: Path) -> Path:
    folder = tmp_path / "hand"
    folder.mkdir()
    return folder


def write_hand(folder: Path, body: str, name: str = "hand.xacro") -> Path:
    path = folder / name
    path.write_text(
        f'<?xml version="1.0"?>\n<robot name="h" {XACRO_NS}>\n  <link name="palm"/>\n'
        f"  {body}\n</robot>\n"
    )
    return path


def refused(path: Path, **kwargs: object) -> tuple[Problem, ...]:
    """The problems of loading ``path``, checked: each names a file, none shows a secret."""
    with pytest.raises(HandDescriptionError) as caught:
        load_hand(path, **kwargs)  # type: ignore[arg-type]
    problems = caught.value.problems
    assert problems
    for problem in problems:
        assert problem.file, problem
        assert "\n" not in str(problem), problem
        assert SECRET not in str(problem), problem
        assert "Traceback" not in str(problem)
    return problems


def leaf(name: str) -> str:
    """A link fixed to the palm (so that the hand stays one tree)."""
    return (
        f'<link name="{name}"/><joint name="{name}_joint" type="fixed"><parent link="palm"/>'
        f'<child link="{name}"/></joint>'
    )


def marker_command(marker: Path) -> str:
    return f"touch {marker}"


# --- 1. no expression runs code --------------------------------------------------------------


#: ``${...}`` payloads; ``{cmd}`` is a shell command that writes the marker file.
CODE_EXECUTION_PAYLOADS = [
    # the example and variants: comprehensions reaching __subclasses__
    "[c for c in ().__class__.__base__.__subclasses__() if c.__name__ == 'Popen'][0]"
    "('{cmd}', shell=True)",
    "[x for x in [1]][0].__class__.__mro__[-1].__subclasses__()",
    "{k: v for k, v in [(1, 2)]}",
    "(c for c in ().__class__.__bases__)",
    # lambdas, defaults, walrus
    "(lambda os=None: os)(1)",
    "(x := 5)",
    # attributes of plain values and of the root namespaces
    "(1).__class__",
    "''.join(['__cla', 'ss__'])",
    "'abc'.upper()",
    "xacro.__dict__",
    "math.__loader__",
    "python.type(1)",
    "python.vars()",
    "python.getattr(1, 'real')",
    "math.factorial(100000)",
    # names that are functions of Python or xacro
    "eval('1')",
    "exec('1')",
    "open('/etc/passwd').read()",
    "__import__('os').system('true')",
    "getattr(1, '__class__')",
    "type(1)",
    "globals()",
    "list(map(str, [1]))",
    "sorted([2, 1])",
    "range(3)",
    # xacro's file and code helpers
    "xacro.load_yaml('/etc/passwd')",
    "load_yaml('/etc/passwd')",
    "xacro.abs_filename('x')",
    "abs_filename('x')",
    "xacro.dotify({})",
    "xacro.tokenize('a b')",
    "xacro.arg('x')",
    "xacro.message('hi')",
    # f-strings, star-args, keywords, bytes, sets, bit operations
    "f'{(1).__class__}'",
    "max(*[1, 2])",
    "round(1.5, ndigits=1)",
    "b'x'",
    "{1, 2}",
    "1 << 10",
    "~1",
    "{**{}}",
]


@pytest.mark.parametrize("payload", CODE_EXECUTION_PAYLOADS)
def test_no_expression_runs_code(hand_dir: Path, tmp_path: Path, payload: str) -> None:
    marker = tmp_path / "MARKER"
    path = write_hand(
        hand_dir, f'<link name="${{{payload.replace("{cmd}", marker_command(marker))}}}"/>'
    )
    (problem,) = refused(path)
    assert problem.file == str(path) and problem.line == 4
    assert "refused" in problem.message or "not allowed" in problem.message
    assert not marker.exists()


def test_expression_text_known_only_at_run_time_is_checked(hand_dir: Path, tmp_path: Path) -> None:
    """``${$(arg x)}`` evaluates text that no static check sees: our interpreter refuses it."""
    marker = tmp_path / "MARKER"
    payload = (
        "[c for c in ().__class__.__base__.__subclasses__() if c.__name__ == 'Popen'][0]"
        f"('{marker_command(marker)}', shell=True)"
    )
    path = write_hand(
        hand_dir, f'<xacro:arg name="x" default="{payload}"/>\n  <link name="${{$(arg x)}}"/>'
    )
    (problem,) = refused(path)
    assert (problem.file, problem.line) == (str(path), 5)
    assert "not allowed" in problem.message and "$(arg x)" in problem.message
    assert not marker.exists()


@pytest.mark.parametrize(
    "body",
    [
        # a property whose value is an expression, evaluated lazily where it is used
        '<xacro:property name="p" value="${().__class__}"/>\n  <link name="${p}"/>',
        # text that becomes an expression in xacrodoc's second pass ($$ escapes one pass)
        '<link name="$${().__class__}"/>',
        # an expression whose text is built by joining strings, then evaluated
        '<xacro:property name="a" value="__cla"/><xacro:property name="b" value="ss__"/>\n'
        '  <xacro:arg name="e" default="()."/>\n  <link name="${$(arg e)${a}${b}}"/>',
        # evaluated comments
        "<!-- xacro:eval-comments -->\n  <!-- ${().__class__} -->",
        # a macro parameter default
        '<xacro:macro name="m" params="x:=${().__class__}"><link name="${x}"/></xacro:macro>\n'
        "  <xacro:m/>",
        # a macro body evaluated at each call
        '<xacro:macro name="m" params="x"><link name="${x.__class__}"/></xacro:macro>\n'
        '  <xacro:m x="1"/>',
        # a property holding a namespace of the root: refused as a value
        '<xacro:property name="p" value="${python}"/>\n  <link name="${p.type(1)}"/>',
    ],
)
def test_indirect_expressions_are_refused(hand_dir: Path, body: str) -> None:
    path = write_hand(hand_dir, body)
    problems = refused(path)
    assert all(p.file == str(path) for p in problems)
    assert any(p.line is not None for p in problems)


@pytest.mark.parametrize(
    "body",
    [
        '<link name="${[c for c in ().__class__.__base__.__subclasses__()]}"/>',
        "<link name=\"${xacro.load_yaml('{secret}')}\"/>",
        '<link name="$(env UNDERACT_TEST_SECRET)"/>',
        '<link name="$(eval 1)"/>',
        '<xacro:element xacro:name="xacro:include" filename="{secret}"/>',
        '<xacro:include filename="{secret}"/>',
        '<link name="${2 ** 100000}"/>',
    ],
)
def test_the_expansion_alone_holds_without_the_checks_before_it(
    hand_dir: Path, secret: Path, tmp_path: Path, body: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each guard is there twice: with the checks of the files as written switched off, the
    expansion still refuses (and names the file and line)."""
    from underact.description import _xacro

    monkeypatch.setattr(_xacro._Checker, "_check_text", lambda *args: None)
    monkeypatch.setattr(_xacro._Checker, "_check_element", lambda *args: None)
    path = write_hand(hand_dir, body.replace("{secret}", str(secret)))
    (problem,) = refused(path)
    assert (problem.file, problem.line) == (str(path), 4)
    assert any(
        words in problem.message
        for words in ("refused", "not allowed", "outside the hand's folder", "over the limit")
    )


def test_python_eval_is_never_called(monkeypatch: pytest.MonkeyPatch) -> None:
    """Expanding every bundled xacro calls neither ``eval`` nor ``exec``, and ``compile`` only
    to build syntax trees (``ast.parse``)."""
    import ast

    import xacro
    from xacro import substitution_args

    from underact.description import _xacro, _xacro_expr

    calls: list[str] = []
    real_compile = builtins.compile

    def no_eval(*args: object, **kwargs: object) -> None:
        calls.append(f"eval/exec {args!r}")
        raise AssertionError("eval or exec called")

    def only_ast(source, filename, mode, flags=0, *args, **kwargs):  # type: ignore[no-untyped-def]
        if not flags & ast.PyCF_ONLY_AST:
            calls.append(f"compile {source!r}")
        return real_compile(source, filename, mode, flags, *args, **kwargs)

    _xacro_expr.parse_expression.cache_clear()
    # names looked up in a module's globals before the built-ins: xacro's own eval and compile,
    # and any our modules would use
    for module in (xacro, substitution_args, _xacro, _xacro_expr):
        monkeypatch.setattr(module, "eval", no_eval, raising=False)
        monkeypatch.setattr(module, "exec", no_eval, raising=False)
        monkeypatch.setattr(module, "compile", no_eval, raising=False)
    monkeypatch.setattr(ast, "compile", only_ast, raising=False)
    for source in sorted((HANDS / "ihy").glob("*.urdf.xacro")):
        load_hand(source)
    assert calls == []


# --- 1. $(...) commands ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("command", "reason"),
    [
        ("$(env UNDERACT_TEST_SECRET)", "reads the environment"),
        ("$(optenv UNDERACT_TEST_SECRET fallback)", "reads the environment"),
        ("$(optenv NOT_SET_ANYWHERE)", "reads the environment"),
        ("$(cwd)", "working directory"),
        ("$(eval 1 + 1)", "runs Python"),
        ("$(eval __import__('os').getcwd())", "runs Python"),
        ("$(anon name)", "random"),
        ("$(exec ls)", "unknown command"),
        ("$(find)", "takes 1 argument"),
        ("$(find ../../etc)", "not a package name"),
        ("$(find /etc)", "not a package name"),
        ("$(arg a b)", "takes 1 argument"),
        ("$(dirname x)", "takes 0 arguments"),
    ],
)
def test_refused_commands(
    hand_dir: Path, secret: Path, command: str, reason: str, allow: bool = False
) -> None:
    path = write_hand(hand_dir, f'<link name="{command}"/>')
    for allow_outside in (False, True):  # the flag never opens these
        (problem,) = refused(path, allow_outside_includes=allow_outside)
        assert (problem.file, problem.line) == (str(path), 4)
        assert reason in problem.message


@pytest.mark.parametrize(
    "body",
    [
        # the command name built at run time
        '<xacro:property name="c" value="env"/>\n  <link name="$(${c} UNDERACT_TEST_SECRET)"/>',
        '<xacro:arg name="c" default="optenv"/>\n  <link name="$($(arg c) HOME)"/>',
        # an argument that smuggles another command
        '<xacro:arg name="n" default="x) $(env UNDERACT_TEST_SECRET"/>\n'
        '  <link name="$(arg $(arg n))"/>',
    ],
)
def test_commands_built_at_run_time_are_refused(hand_dir: Path, secret: Path, body: str) -> None:
    path = write_hand(hand_dir, body)
    for problem in refused(path):
        assert problem.file == str(path) and problem.line is not None
        assert "refused" in problem.message or "not valid" in problem.message


def test_arg_find_and_dirname_work(hand_dir: Path) -> None:
    (hand_dir / "package.xml").write_text("<package><name>my_hand</name></package>")
    path = write_hand(
        hand_dir,
        '<xacro:arg name="side" default="left"/>\n'
        f"  {leaf('$(arg side)_finger')}\n"
        '  <material name="$(find my_hand)|$(dirname)"/>',
    )
    desc = load_hand(path)
    assert "left_finger" in desc.links
    assert f'name="{hand_dir}|{hand_dir}"'.encode() in desc.urdf_xml


# --- 1. includes -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "body",
    [
        '<xacro:element xacro:name="xacro:include" filename="{secret}"/>',
        "<xacro:element xacro:name=\"${{'xacro:' + 'include'}}\" filename=\"{secret}\"/>",
        '<xacro:property name="n" value="xacro:include"/>\n'
        '  <xacro:element xacro:name="${{n}}" filename="{secret}"/>',
        '<link name="a"><xacro:attribute name="xacro:x" value="1"/></link>',
        '<xacro:include filename="{secret}"/>',
        '<xacro:include filename="../outside/secret.xacro"/>',
        '<xacro:property name="d" value=".."/>\n'
        '  <xacro:include filename="${{d}}/outside/secret.xacro"/>',
        '<xacro:arg name="f" default="{secret}"/>\n  <xacro:include filename="$(arg f)"/>',
        '<xacro:include filename="../outside/*.xacro"/>',
        "<xacro:include filename=\"${{'../outside/'}}*.xacro\"/>",
        "<xacro:include filename=\"${{'/'}}*/../{secret}\"/>",
        '<xacro:include filename="$(dirname)/../outside/secret.xacro"/>',
    ],
)
def test_includes_stay_in_the_folder(hand_dir: Path, secret: Path, body: str) -> None:
    path = write_hand(hand_dir, body.format(secret=secret))
    problems = refused(path)
    assert all(p.file == str(path) for p in problems)
    messages = " ".join(p.message for p in problems)
    assert "outside the hand's folder" in messages or "xacro namespace" in messages


@pytest.mark.parametrize(
    "spec", ["{outside}/*", "${{'{outside}'}}/*.xacro", "{outside}/../outside/[s]ecret.xacro"]
)
def test_a_pattern_outside_is_refused_before_listing(
    hand_dir: Path, secret: Path, spec: str
) -> None:
    """The names of files outside the folder are not shown (nor listed)."""
    path = write_hand(hand_dir, f'<xacro:include filename="{spec.format(outside=secret.parent)}"/>')
    (problem,) = refused(path)
    assert "reaches outside the hand's folder" in problem.message
    assert "secret.xacro" not in problem.message.replace("[s]ecret.xacro", "")


def test_include_through_a_symlink_out_of_the_folder(hand_dir: Path, secret: Path) -> None:
    (hand_dir / "finger.xacro").symlink_to(secret)
    path = write_hand(hand_dir, '<xacro:include filename="finger.xacro"/>')
    (problem,) = refused(path)
    assert "outside the hand's folder" in problem.message
    path = write_hand(
        hand_dir, '<xacro:property name="f" value="finger"/><xacro:include filename="${f}.xacro"/>'
    )
    (problem,) = refused(path)
    assert "outside the hand's folder" in problem.message


def test_find_of_a_package_above_does_not_reach_outside(tmp_path: Path, secret: Path) -> None:
    package = tmp_path / "pkg"
    (package / "urdf").mkdir(parents=True)
    (package / "package.xml").write_text("<package><name>pkg</name></package>")
    path = write_hand(
        package / "urdf", '<xacro:include filename="$(find pkg)/../outside/s.xacro"/>'
    )
    (problem,) = refused(path)
    assert "outside the hand's folder" in problem.message
    path = write_hand(
        package / "urdf",
        '<xacro:property name="p" value="pkg"/>\n'
        '  <xacro:include filename="$(find ${p})/../outside/secret.xacro"/>',
    )
    (problem,) = refused(path)
    assert "outside the hand's folder" in problem.message


def test_computed_include_inside_the_folder_works(hand_dir: Path) -> None:
    (hand_dir / "parts").mkdir()
    (hand_dir / "parts" / "finger.xacro").write_text(f"<robot {XACRO_NS}>{leaf('tip')}</robot>")
    (hand_dir / "more").mkdir()
    (hand_dir / "more" / "thumb.xacro").write_text(f"<robot {XACRO_NS}>{leaf('thumb')}</robot>")
    path = write_hand(
        hand_dir,
        '<xacro:property name="part" value="finger"/>\n'
        '  <xacro:include filename="parts/${part}.xacro"/>\n'
        '  <xacro:include filename="${\'more\'}/*.xacro" ns="again"/>',
    )
    assert load_hand(path).links == ("palm", "tip", "thumb")


def test_a_file_included_at_run_time_is_checked_like_the_others(hand_dir: Path) -> None:
    (hand_dir / "finger.xacro").write_text(
        f'<robot {XACRO_NS}>\n<link name="${{(1).__class__}}"/>\n</robot>\n'
    )
    path = write_hand(
        hand_dir, '<xacro:property name="f" value="finger"/><xacro:include filename="${f}.xacro"/>'
    )
    (problem,) = refused(path)
    assert (problem.file, problem.line) == (str(hand_dir / "finger.xacro"), 2)


# --- 1. sizes --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "payload",
    [
        "10 ** 10 ** 10",
        "9 ** 9 ** 9",
        "2 ** 100000",
        "(2 ** 4000) * (2 ** 4000)",
        "'a' * 10 ** 9",
        "[1] * 10 ** 9",
        "('ab',) * 10 ** 8",
        "'%999999999s' % 'a'",
        "int('9' * 5000)",
        "round(5, -10 ** 8)",
        "1.5 ** 1e10",
        "(-8) ** 0.5",
        "1 / 0",
        "1 % 0",
        "'a' + 1",
        "[1, 2][5]",
        "{'a': 1}['b']",
        "[" * 100 + "1" + "]" * 100,
        "-" * 100 + "1",
        "+".join(["1"] * 3000),
        "1" + " + 1" * 3000,
    ],
)
def test_sizes_are_bounded(hand_dir: Path, payload: str) -> None:
    path = write_hand(hand_dir, f'<link name="${{{payload}}}"/>')
    (problem,) = refused(path)
    assert problem.file == str(path)


def test_text_doubling_through_properties_is_bounded(hand_dir: Path) -> None:
    lines = ['<xacro:property name="p0" value="' + "x" * 1000 + '"/>']
    lines += [
        f'<xacro:property name="p{i}" value="${{p{i - 1}}}${{p{i - 1}}}"/>' for i in range(1, 40)
    ]
    lines += ['<link name="${p39}"/>']
    path = write_hand(hand_dir, "\n  ".join(lines))
    (problem,) = refused(path)
    assert "over the limit" in problem.message


def test_list_doubling_through_properties_is_bounded(hand_dir: Path) -> None:
    lines = ['<xacro:property name="p0" value="${[1, 2]}"/>']
    lines += [
        f'<xacro:property name="p{i}" value="${{[p{i - 1}, p{i - 1}]}}"/>' for i in range(1, 60)
    ]
    lines += ['<link name="${str(p59)}"/>']
    path = write_hand(hand_dir, "\n  ".join(lines))
    (problem,) = refused(path)
    assert "limit" in problem.message or "nested" in problem.message


def test_a_macro_calling_itself_is_stopped(hand_dir: Path) -> None:
    path = write_hand(
        hand_dir, '<xacro:macro name="m" params="">\n<xacro:m/>\n</xacro:macro>\n  <xacro:m/>'
    )
    (problem,) = refused(path)
    assert "nest more than" in problem.message


def test_a_macro_explosion_is_stopped(hand_dir: Path) -> None:
    """Each level calls the one below twice: 2**30 links if nothing stopped it."""
    macros = ['<xacro:macro name="m0" params="p"><link name="${p}"/></xacro:macro>']
    for level in range(1, 31):
        below = f"m{level - 1}"
        macros.append(
            f'<xacro:macro name="m{level}" params="p"><xacro:{below} p="${{p}}a"/>'
            f'<xacro:{below} p="${{p}}b"/></xacro:macro>'
        )
    path = write_hand(hand_dir, "\n  ".join([*macros, '<xacro:m30 p="x"/>']))
    (problem,) = refused(path)
    assert "refused" in problem.message and "macro" in problem.message


def test_comments_cloned_by_macros_are_bounded(hand_dir: Path) -> None:
    comment = "<!--" + "c" * 100_000 + "-->"
    macros = [f'<xacro:macro name="m0">{comment}</xacro:macro>']
    for level in range(1, 16):
        below = f"m{level - 1}"
        macros.append(f'<xacro:macro name="m{level}">' + f"<xacro:{below}/>" * 4 + "</xacro:macro>")
    path = write_hand(hand_dir, "\n  ".join([*macros, "<xacro:m15/>"]))
    refused(path)


# --- 3. bounded reads ------------------------------------------------------------------------


@pytest.fixture(params=["hand.urdf", "hand.xacro", "include", "sidecar"])
def where(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def load_with_bad_file(folder: Path, where: str, make_bad: object) -> tuple[Path, Path, dict]:
    """A hand whose ``where`` file is the one ``make_bad(path)`` makes."""
    assert callable(make_bad)
    kwargs: dict[str, object] = {}
    if where in ("hand.urdf", "hand.xacro"):
        bad = folder / where
        make_bad(bad)
        return bad, bad, kwargs
    if where == "include":
        bad = folder / "part.xacro"
        make_bad(bad)
        return write_hand(folder, '<xacro:include filename="part.xacro"/>'), bad, kwargs
    bad = folder / "sidecar.xml"
    make_bad(bad)
    urdf = folder / "plain.urdf"
    urdf.write_text('<robot name="h"><link name="palm"/></robot>')
    kwargs["annotations"] = bad
    return urdf, bad, kwargs


def make_fifo(path: Path) -> None:
    os.mkfifo(path)


def make_dev_zero(path: Path) -> None:
    path.symlink_to("/dev/zero")


def make_folder(path: Path) -> None:
    path.mkdir()


def make_huge(path: Path) -> None:
    with open(path, "wb") as f:
        f.truncate(65 * 1024 * 1024)  # sparse: no disk used


@POSIX_ONLY
@pytest.mark.parametrize(
    ("make_bad", "reason"),
    [
        (make_fifo, "not a regular file"),
        (make_dev_zero, "not a regular file"),
        (make_folder, "is a folder"),
        (make_huge, "over the 64 MiB limit"),
    ],
)
def test_files_that_are_not_read(hand_dir: Path, where: str, make_bad: object, reason: str) -> None:
    path, bad, kwargs = load_with_bad_file(hand_dir, where, make_bad)
    problems = refused(path, **kwargs)
    if where == "include" and make_bad is make_dev_zero:  # the link leaves the folder
        (problem,) = problems
        assert problem.file == str(path) and "outside the hand's folder" in problem.message
        return
    assert any(p.file == str(bad) and reason in p.message for p in problems), problems


@POSIX_ONLY
def test_a_package_xml_that_is_a_fifo_is_not_opened(tmp_path: Path) -> None:
    package = tmp_path / "pkg"
    (package / "urdf").mkdir(parents=True)
    os.mkfifo(package / "package.xml")
    path = write_hand(package / "urdf", '<xacro:include filename="$(find pkg)/x.xacro"/>')
    (problem,) = refused(path)
    assert "no package.xml with <name>pkg</name>" in problem.message


# --- meshes ----------------------------------------------------------------------------------


def mesh_urdf(folder: Path, filename: str) -> Path:
    path = folder / "mesh.urdf"
    path.write_text(
        '<robot name="m">\n<link name="palm"/>\n<link name="a">\n'
        f'<visual><geometry><mesh filename="{filename}"/></geometry></visual>\n'
        "</link>\n"
        '<joint name="j" type="revolute"><parent link="palm"/><child link="a"/>'
        '<axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>\n'
        "</robot>\n"
    )
    return path


@pytest.mark.parametrize(
    "filename",
    [
        "../outside/secret.stl",
        "{outside}/secret.stl",
        "file://{outside}/secret.stl",
        "package://outside/secret.stl",
        "package://etc/passwd",
        "model://etc/passwd",
        "/etc/passwd",
        "package://hand/../outside/secret.stl",
        "package://{tmp_rel}/outside/secret.stl",
        "meshes/link_out.stl",
        "meshes/zero.stl",
        "meshes/fifo.stl",
        "meshes/huge.stl",
    ],
)
@POSIX_ONLY
def test_meshes_stay_in_trusted_folders(hand_dir: Path, tmp_path: Path, filename: str) -> None:
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.stl").write_text(SECRET)
    meshes = hand_dir / "meshes"
    meshes.mkdir()
    (meshes / "link_out.stl").symlink_to(outside / "secret.stl")
    (meshes / "zero.stl").symlink_to("/dev/zero")
    os.mkfifo(meshes / "fifo.stl")
    make_huge(meshes / "huge.stl")
    name = filename.format(outside=outside, tmp_rel=str(tmp_path).lstrip("/"))
    path = mesh_urdf(hand_dir, name)
    (problem,) = refused(path)
    assert (problem.file, problem.line, problem.element) == (str(path), 4, "<mesh>")
    assert "outside the hand's folder" in problem.message or "is not read" in problem.message


@pytest.mark.parametrize(
    ("mesh", "content"),
    [
        (
            "a.dae",
            '<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema"><library_images>'
            "<image><init_from>{outside}/secret.stl</init_from></image></library_images></COLLADA>",
        ),
        (
            "b.dae",
            "<COLLADA><library_images><image><init_from>../../outside/secret.stl"
            "</init_from></image></library_images></COLLADA>",
        ),
        ("c.dae", '<!DOCTYPE c [<!ENTITY s SYSTEM "file://{outside}/secret.stl">]><COLLADA/>'),
        ("d.obj", "mtllib /dev/zero\nv 0 0 0\n"),
        ("e.obj", "v 0 0 0\nmtllib ok.mtl ../../outside/secret.stl\n"),
    ],
)
def test_files_named_by_a_mesh_stay_in_trusted_folders(
    hand_dir: Path, tmp_path: Path, mesh: str, content: str
) -> None:
    """The meshcat view embeds a Collada file's images; the mesh loader reads ``mtllib``."""
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.stl").write_text(SECRET)
    (hand_dir / "meshes").mkdir()
    (hand_dir / "meshes" / "ok.mtl").write_text("newmtl a\n")
    (hand_dir / "meshes" / mesh).write_text(content.format(outside=outside))
    path = mesh_urdf(hand_dir, f"meshes/{mesh}")
    (problem,) = refused(path)
    assert (problem.file, problem.line) == (str(path), 4)
    assert "outside the hand's folder" in problem.message or "entities" in problem.message
    (hand_dir / "meshes" / mesh).write_text(
        "v 0 0 0\nmtllib ok.mtl\n" if mesh.endswith("obj") else "<COLLADA/>"
    )
    assert load_hand(path).links == ("palm", "a")


def test_meshes_inside_the_folder_or_missing_load(hand_dir: Path) -> None:
    (hand_dir / "meshes").mkdir()
    (hand_dir / "meshes" / "a.stl").write_text("solid a\nendsolid a\n")
    for name in ("meshes/a.stl", "package://hand/meshes/a.stl", "package://nowhere/a.stl"):
        assert load_hand(mesh_urdf(hand_dir, name)).links == ("palm", "a")


def test_a_ros_package_holding_the_hand_may_hold_its_meshes(tmp_path: Path) -> None:
    package = tmp_path / "my_hand"
    (package / "urdf").mkdir(parents=True)
    (package / "meshes").mkdir()
    (package / "meshes" / "a.stl").write_text("solid a\nendsolid a\n")
    (package / "package.xml").write_text("<package><name>my_hand</name></package>")
    assert load_hand(mesh_urdf(package / "urdf", "package://my_hand/meshes/a.stl")).links
    (package / "package.xml").write_text("<package><name>other</name></package>")
    refused(mesh_urdf(package / "urdf", "package://my_hand/meshes/a.stl"))


# --- what keeps working ----------------------------------------------------------------------


def test_bundled_xacro_hands_expand_as_xacro_expands_them() -> None:
    """Our evaluation gives, byte for byte, what xacro's own gives for the bundled hands."""
    import xacro
    from xacrodoc import XacroDoc

    sources = sorted((HANDS / "ihy").glob("*.urdf.xacro"))
    assert len(sources) >= 6
    for source in sources:
        ours = load_hand(source).urdf_xml.decode()
        saved = (xacro.filestack, xacro.macrostack)
        xacro.init_stacks(str(source))
        try:
            theirs = XacroDoc.from_string(
                source.read_text(), resolve_packages=False, rootdir=source.parent
            ).to_urdf_string()
        finally:
            xacro.filestack, xacro.macrostack = saved
        assert ours == theirs, source


def test_the_accepted_grammar(hand_dir: Path) -> None:
    (hand_dir / "dims.xacro").write_text(
        f'<robot {XACRO_NS}><xacro:property name="width" value="0.02"/>'
        '<xacro:property name="tags" value="${[1, 2, 3]}"/>'
        '<xacro:include filename="inner.xacro" ns="inner"/></robot>'
    )
    (hand_dir / "inner.xacro").write_text(
        f'<robot {XACRO_NS}><xacro:property name="three" value="${{1 + 2}}"/></robot>'
    )
    path = write_hand(
        hand_dir,
        """<xacro:include filename="dims.xacro" ns="dims"/>
  <xacro:property name="mm" value="0.001"/>
  <xacro:property name="length" value="${40 * mm}"/>
  <xacro:property name="table" value="${[0, (2, 3)]}"/>
  <xacro:macro name="finger" params="prefix angle:=30 side:=^|left">
    <link name="${prefix}_${side}"/>
    <joint name="${prefix}_j" type="revolute">
      <parent link="palm"/><child link="${prefix}_${side}"/>
      <origin xyz="${length * cos(radians(angle))} ${-length if side == 'right' else length} 0"
              rpy="0 0 ${math.pi / 2 - atan2(1, 1)}"/>
      <axis xyz="0 0 1"/>
      <limit lower="0" upper="${min(pi / 2, 2.0) if angle > 10 and not False else 0}"
             effort="${abs(-2) ** 2}" velocity="${round(sqrt(2), 3)}"/>
    </joint>
  </xacro:macro>
  <xacro:property name="side" value="right"/>
  <xacro:finger prefix="f1"/>
  <xacro:finger prefix="f2" angle="${dims.width * 1000 + 1}"/>
  """
        + leaf("t_${table[1][1]}_${len(dims.tags)}_${dims.tags[-1]}_${int(7 // 2)}_${7 % 4}")
        + leaf("n_${dims.inner.three}")
        + leaf("s_${'ab' * 2}${str(1 &lt; 2 &lt;= 3)}_${'x' in 'xyz'}_${(1, 2)[0:1]}"),
    )
    desc = load_hand(path)
    assert desc.links == (
        "palm",
        "f1_right",
        "f2_right",
        "t_3_3_3_3_3",
        "n_3",
        "s_ababTrue_True_(1,)",
    )
    f1, f2 = desc.joint("f1_j"), desc.joint("f2_j")
    assert f1.xyz == pytest.approx((0.04 * 0.8660254037844387, -0.04, 0.0))
    assert f2.xyz[0] == pytest.approx(0.04 * math.cos(math.radians(21)))  # 0.02 m -> 21 deg
    assert f1.rpy[2] == pytest.approx(3.141592653589793 / 4)
    assert f1.upper == pytest.approx(3.141592653589793 / 2)


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("1 + 2 * 3", 7),
        ("2 ** -1", 0.5),
        ("-(3 // 2)", -1),
        ("1 < 2 < 3", True),
        ("1 < 3 < 2", False),
        ("0 or 'x'", "x"),
        ("1 and 0", 0),
        ("None is None", True),
        ("'a' not in 'bcd'", True),
        ("[1, 2] + [3]", [1, 2, 3]),
        ("'ab'[::-1]", "ba"),
        ("max(1, 5, 3) - min([4, 2])", 3),
        ("float('1e3') + int('7') + bool(0)", 1007.0),
        ("math.floor(2.5) + ceil(2.5) + fabs(-1) + hypot(3, 4)", 11.0),
        ("degrees(pi) + log(e) + exp(0) + tau / tau", 183.0),
        ("python.abs(-3) + python.len('ab')", 5),
    ],
)
def test_interpreter_values(text: str, value: object) -> None:
    class NoSymbols:
        def lookup(self, name: str) -> object:
            from underact.description._xacro_expr import MISSING

            return MISSING

        def is_namespace(self, value: object) -> bool:
            return False

        def member(self, namespace: object, name: str) -> object:
            raise AssertionError

    assert evaluate(text, NoSymbols()) == value


def test_the_grammar_refuses_before_evaluating() -> None:
    with pytest.raises(ExpressionError, match="not allowed"):
        parse_expression("[x for x in (1,)]")
    with pytest.raises(ExpressionError, match="over the limit"):
        parse_expression("1" * 20_000)
    assert parse_expression("a.b.c + 1") is not None  # a namespace inside a namespace


# --- the command line ------------------------------------------------------------------------


def test_cli_prints_one_line_and_exits_2(hand_dir: Path, tmp_path: Path) -> None:
    marker = tmp_path / "MARKER"
    path = write_hand(hand_dir, f"<link name=\"${{xacro.load_yaml('{marker}')}}\"/>")
    underact = Path(sys.executable).parent / "underact"
    result = subprocess.run(
        [str(underact), "info", str(path)], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    (line,) = lines
    assert line.startswith(f"underact: error: {path}:4: ") and "load_yaml" in line
    assert "Traceback" not in result.stderr and not marker.exists()
