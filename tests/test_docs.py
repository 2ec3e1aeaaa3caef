"""The documentation site: the strict MkDocs build and the checks that keep it true.

``test_site`` builds the whole site (``mkdocs build --strict``, the command of
``scripts/docs.sh``) into a temporary folder with the session's ROM cache (the executed
pages use the test config), so the suite — and CI, through ``bash scripts/test.sh`` —
fails on a broken link, a missing API reference or an executed page that raises. The
other tests are cheap: the reST → Markdown converter of the docstrings, the names of the
tests the physics pages cite, the units of the config fields, the README's links, and
that the code names no issue or review-round numbers (a user cannot look them up).
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import textwrap
import typing
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_gen"))

#: pages whose executed output the build must have produced (a phrase of the output)
EXECUTED = {
    "tutorials/make-and-step/index.html": "steps, return",
    "tutorials/train-and-evaluate/index.html": "RMS ratio vs open loop",
    "tutorials/custom-controller/index.html": "M_y oscillation vs open loop",
    "tutorials/reproduce-study/index.html": "VI.C.1",
    "physics/aero/index.html": "<svg",
    "physics/coupling/index.html": "<svg",
}


def _mkdocs(args: list[str], cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    try:
        import mkdocs  # noqa: F401
    except ImportError:  # the dev extra includes the docs extra: a missing one is a bug
        pytest.fail("mkdocs is not installed: pip install -e '.[docs]' (part of '.[dev]')")
    env = {**os.environ, "DISABLE_MKDOCS_2_WARNING": "true", "NO_MKDOCS_2_WARNING": "1",
           "MPLBACKEND": "Agg"}
    env["HSV_GYM_DOCS_CACHE"] = os.environ["HSV_GYM_CACHE"]  # the session's test cache
    return subprocess.run([sys.executable, "-m", "mkdocs", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    r = _mkdocs(["build", "--strict", "--site-dir", str(out)], ROOT, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-6000:]
    return out


def test_site_builds_strict_with_generated_and_executed_pages(site):
    from hsv_gym.envs import ENV_IDS

    for env_id in ENV_IDS:
        name = re.sub(r"(?<!^)(?=[A-Z])", "-", env_id.split("/")[1].split("-v")[0]).lower()
        page = (site / "environments" / name / "index.html").read_text()
        assert env_id in page and "Observation Space" in page and "Version History" in page
        for fig in ("frame", "history"):
            assert (site / "environments" / f"{name}-{fig}.png").stat().st_size > 10_000
    for page, phrase in EXECUTED.items():
        assert phrase in (site / page).read_text(), page
    api = site / "reference" / "api"
    assert (api / "hsv_gym" / "envs" / "coupled_pitch" / "index.html").is_file()
    assert (api / "hsv_gym_agents" / "baselines" / "index.html").is_file()
    cli = (site / "reference" / "cli" / "index.html").read_text()
    from hsv_gym.cli import available_commands

    for name in available_commands():
        assert f"hsv-gym {name}" in cli, name
    config = (site / "reference" / "config" / "index.html").read_text()
    assert "transition_reynolds" in config and "alpha_deg" in config


def test_site_renders_offline_and_tables_have_headers(site):
    """Regression: the equations showed as raw TeX offline (MathJax came from a CDN), and
    some tables rendered an empty header row. No page may load a script or stylesheet
    from the network; every page with math loads the vendored MathJax, which is in the
    site; no table header is all empty."""
    import html.parser

    class Page(html.parser.HTMLParser):
        def __init__(self) -> None:
            super().__init__()
            self.remote: list[str] = []
            self.scripts: list[str] = []
            self.math = 0
            self.headers: list[list[str]] = []
            self._th: list[str] | None = None
            self._in_th = False

        def handle_starttag(self, tag, attrs):
            a = dict(attrs)
            url = a.get("src") if tag == "script" else (
                a.get("href") if tag == "link" and a.get("rel") in ("stylesheet",
                                                                   "preload") else None)
            if url:
                self.scripts.append(url)
                if url.startswith(("http:", "https:", "//")):
                    self.remote.append(url)
            if "arithmatex" in (a.get("class") or "").split():
                self.math += 1
            if tag == "thead":
                self._th = []
            elif tag == "th" and self._th is not None:
                self._th.append("")
                self._in_th = True

        def handle_data(self, data):
            if self._in_th and self._th is not None:
                self._th[-1] += data.strip()

        def handle_endtag(self, tag):
            if tag == "th":
                self._in_th = False
            elif tag == "thead" and self._th is not None:
                self.headers.append(self._th)
                self._th = None

    pages = sorted(site.rglob("*.html"))
    math_pages = 0
    for page in pages:
        parsed = Page()
        parsed.feed(page.read_text(encoding="utf-8"))
        rel = page.relative_to(site)
        assert not parsed.remote, (rel, parsed.remote)
        for head in parsed.headers:
            assert any(head), (rel, head)
        if parsed.math:
            math_pages += 1
            mj = [u for u in parsed.scripts if u.endswith("mathjax/tex-svg-full.js")]
            assert mj, rel
            assert (page.parent / mj[0]).resolve().is_file(), (rel, mj[0])
    assert math_pages >= 10  # the physics pages, tutorials, the config reference
    assert (site / "_assets" / "mathjax" / "LICENSE").is_file()


def test_cache_format_page_names_the_current_files():
    """Regression: the cache-format page showed old file names (_v5, ecsw-1)."""
    from hsv_gym.cache import CACHE_FORMAT
    from hsv_gym.hyperreduction import FLUX_VERSION, VERSION
    from hsv_gym.rom.bundle import FORMAT_VERSION

    page = (ROOT / "docs" / "reference" / "cache-format.md").read_text()
    for name in (f"rom_<config>_<config hash>_v{FORMAT_VERSION}.npz",
                 f"hyperreduction_<config>_<hash>_{VERSION}_c{CACHE_FORMAT}.npz",
                 f"fluxdeim_<config>_<hash>_{FLUX_VERSION}_c{CACHE_FORMAT}.npz",
                 f"`format` (cache format, {CACHE_FORMAT})"):
        assert name in page, name


def test_strict_build_fails_on_a_broken_link_and_on_a_raising_block(tmp_path):
    """The two failures the site relies on strict mode for (a canary on the installed
    MkDocs / markdown-exec versions)."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "mkdocs.yml").write_text(textwrap.dedent("""
        site_name: canary
        strict: true
        plugins: [markdown-exec]
        markdown_extensions: [pymdownx.superfences]
        nav: [index.md]
    """))
    page = tmp_path / "docs" / "index.md"
    for body in ("[gone](missing.md)\n",
                 '```python exec="on"\nraise RuntimeError("tutorial broke")\n```\n'):
        page.write_text(f"# Canary\n\n{body}")
        r = _mkdocs(["build", "--strict", "--site-dir", str(tmp_path / "site")], tmp_path,
                    timeout=120)
        assert r.returncode != 0, body
    page.write_text('# Canary\n\n```python exec="on"\nprint("fine")\n```\n')
    r = _mkdocs(["build", "--strict", "--site-dir", str(tmp_path / "site")], tmp_path,
                timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]


def test_rst_markup_becomes_markdown():
    from rst2md import convert

    doc = textwrap.dedent("""\
        Uses :func:`oblique_shock` and :class:`~hsv_gym.flow.EdgeState`, ``code``,
        :math:`k^*_{uu}(T)` split
        over lines, :math:`a
        + b`, K*(T) = K(T) + K_G, *emphasis* stays, ``x`` closed.
        * a list item with ``y``

        Parameters
        ----------
        M1 : upstream Mach number
            continued.

        Example::

            x = 1

        .. math::
            r = -w_m

            s = 1
        """)
    md = convert(doc, resolve=lambda name: f"hsv_gym.flow.{name}")
    assert '<autoref identifier="hsv_gym.flow.oblique_shock" optional>' in md
    assert "<code>EdgeState</code>" in md and "`code`" in md
    assert "$k^*_{uu}(T)$" in md and "$a + b$" in md
    assert r"K\*(T)" in md and "*emphasis*" in md
    assert "\n* a list item with `y`" in md  # a closed span joins no lines
    assert "**Parameters**" in md and "- `M1` — upstream Mach number" in md
    assert "Example:\n\n```text\nx = 1\n```" in md
    assert md.count("$$") == 4


def _cited_tests() -> set[tuple[str, str]]:
    cited = set()
    for page in DOCS.rglob("*.md"):
        cited |= set(re.findall(r"tests/(test_\w+\.py)::(test_\w+)", page.read_text()))
    return cited


def test_tests_cited_by_the_docs_exist():
    cited = _cited_tests()
    assert len(cited) > 40
    missing = []
    for fname, func in sorted(cited):
        path = ROOT / "tests" / fname
        names = ({n.name for n in ast.walk(ast.parse(path.read_text()))
                  if isinstance(n, ast.FunctionDef)} if path.is_file() else set())
        if func not in names:
            missing.append(f"tests/{fname}::{func}")
    assert not missing, f"docs pages cite tests that do not exist: {missing}"


def _float_fields():
    from pydantic import BaseModel

    from hsv_gym import config

    for name in config.__all__:
        model = getattr(config, name)
        if isinstance(model, type) and issubclass(model, BaseModel):
            for key, info in model.model_fields.items():
                ann = info.annotation
                if ann is float or float in typing.get_args(ann):
                    yield f"{name}.{key}", info.description or ""


def test_every_float_config_field_states_its_unit():
    """The generated configuration reference reads the unit from ``[unit]`` in the field
    description (``[-]`` for a dimensionless number)."""
    missing = [k for k, desc in _float_fields() if not re.search(r"\[[^\]]+\]", desc)]
    assert not missing, (f"add the unit as '[unit]' to the Field description of {missing} "
                         "in hsv_gym/config.py (it is shown on the docs' config page)")


def test_readme_links_resolve_and_point_to_the_site():
    readme = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", readme)
    local = [link for link in links if not re.match(r"[a-z]+://", link)]
    assert any(link.startswith("docs/") for link in local)
    for link in local:
        assert (ROOT / link).exists(), link
    # the two commands of the Quick start (the README's test command is what CI runs)
    assert "bash scripts/demo.sh" in readme and "bash scripts/test.sh" in readme


#: a reference to the project's internal tracker or review rounds, which a user of the
#: package cannot look up: "issue 17", "Issue 31 (8)", "issues #3", "PR 12", "round 4",
#: "round-1 kernel". DAgger's "round 0" (the teacher's round, ``rounds[0]`` of
#: hsv_gym_agents.imitation) is a term of the method, so a round number starts at 1;
#: "the GitHub issue tracker" or "3 timing rounds" name no number and pass.
TRACKER_REF = re.compile(r"\b(?:issues?\s+#?\d+|(?-i:PR)\s+#?\d+|pull request\s+#?\d+"
                         r"|rounds?[- ][1-9]\d*\b)", re.IGNORECASE)
#: the code the check reads: (folder, file patterns); agents/results/ holds reports
CODE_FILES = (("hsv_gym", ("*.py",)), ("agents", ("*.py", "*.yml")),
              ("benchmarks", ("*.py", "*.sh", "*.yml")), ("scripts", ("*.py", "*.sh", "*.yml")),
              ("examples", ("*.py", "*.sh", "*.yml")))


def test_tracker_reference_pattern():
    for text in ("(issue 17 §2)", "Issue 31 (8): a manifest", "see issues #3", "PR 12",
                 "round 4's ROM", "Round 10", "the round-1 kernel", "rounds 2-4",
                 "(issue\n    17)"):
        assert TRACKER_REF.search(text), text
    for text in ("the GitHub issue tracker", "round 0 must be the teacher's", "rounds[0]",
                 "3 rounds of each", "interleaved rounds", "round(x, 2)", "round-off",
                 "Pr 0.72"):
        assert not TRACKER_REF.search(text), text


def test_code_names_no_issue_or_round_numbers():
    """Comments, docstrings and messages state the fact or the reason itself, not the
    number of the issue or review round it came from (the reader of the package has no
    access to either)."""
    here = Path(__file__).resolve()
    hits, n_files = [], 0
    for folder, patterns in CODE_FILES:
        for pattern in patterns:
            for path in sorted((ROOT / folder).rglob(pattern)):
                if path.resolve() == here or "results" in path.relative_to(ROOT).parts:
                    continue
                n_files += 1
                text = path.read_text(encoding="utf-8")
                for m in TRACKER_REF.finditer(text):  # a match may wrap a line
                    line = text.count("\n", 0, m.start()) + 1
                    hits.append(f"{path.relative_to(ROOT)}:{line}: {m.group(0)!r}")
    assert n_files > 100
    assert not hits, ("say what happened or why instead of naming an issue or round:\n"
                      + "\n".join(hits))
