"""Pictures of trees: graphviz DOT text with the paper's symbols, and SVG/PNG through graphviz's ``dot``.

Shapes follow the paper's figures: a sequence is a box labelled ``→``, a fallback ``?``, a parallel
``⇉``, a decorator a diamond with its kind (``◇ inverter``, ``◇ retry ×3``); an action is a rectangle and
a condition an ellipse, each with its label. An LTM node's name is written small under its symbol;
Algorithm 1's wrappers show the symbol only, as in the figures.

With the statuses of one tick (see :mod:`rbt_cli.interop.statuses`) each node is filled by its status
(SUCCESS green, FAILURE red, RUNNING yellow; white when it was not ticked, or grey when the trace did
not record it), and the dynamically allocated branch -- the subtree the Instantiator put in the
execute-subtree slot -- is outlined in orange, like the paper's figure.

The DOT text is generated here (no Python graphviz package). :func:`render` runs the ``dot`` binary
for SVG/PNG when it is on PATH, and says how to install it when it is not.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

from rbt_cli.errors import Problem, RbtError
from rbt_cli.ltm.model import DecoratorSpec
from rbt_cli.tree.instantiate import PlanNode

SYMBOLS = {"sequence": "→", "fallback": "?", "parallel": "⇉", "decorator": "◇"}
FILL = {"SUCCESS": "#a8dc8c", "FAILURE": "#f08a8a", "RUNNING": "#fbe27a"}
NOT_TICKED = "#ffffff"
UNKNOWN = "#e6e6e6"
DYNAMIC = "#ff7f0e"
FONT = "DejaVu Sans"
DOT_TIMEOUT_S = 60

ImageFormat = Literal["svg", "png"]


@dataclass(frozen=True)
class Colouring:
    """What to colour: ``statuses`` by dotted path (None: none recorded), the dynamic branch's path,
    a caption, and whether the root's status alone is known (``root_status``)."""

    statuses: Mapping[str, str] | None = None
    root_status: str | None = None
    dynamic: str | None = None
    dynamic_label: str = ""
    caption: tuple[str, ...] = field(default_factory=tuple)


def _html(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


def decorator_text(spec: DecoratorSpec | None) -> str:
    """``inverter``, ``retry ×3``, ``timeout 5 s`` ... for a decorator's diamond."""
    if spec is None:
        return "inverter"
    if spec.kind == "retry":
        return f"retry ×{int(spec.args.get('attempts', 1))}"
    if spec.kind == "timeout":
        return f"timeout {float(spec.args.get('seconds', 1.0)):g} s"
    return spec.kind.replace("_", " ")


def _label(node: PlanNode) -> str:
    if node.kind in ("action", "condition"):
        return f"<{_html(node.name)}>"
    symbol = SYMBOLS[node.kind]
    head = f'<FONT POINT-SIZE="18">{symbol}</FONT>'
    if node.kind == "decorator":
        head += f'<BR/><FONT POINT-SIZE="10">{_html(decorator_text(node.decorator))}</FONT>'
    if node.origin:  # an LTM node; wrappers show the symbol only
        head += f'<BR/><FONT POINT-SIZE="9" COLOR="#444444">{_html(node.name)}</FONT>'
    return f"<{head}>"


def _shape(kind: str) -> str:
    if kind == "action":
        return 'shape=box, style="filled"'
    if kind == "condition":
        return 'shape=ellipse, style="filled"'
    if kind == "decorator":
        return 'shape=diamond, style="filled", margin="0.02,0.02"'
    return 'shape=box, style="filled,bold", margin="0.12,0.04"'


def to_dot(root: PlanNode, colouring: Colouring | None = None, *, title: str = "") -> str:
    """The DOT text of the tree under ``root``, coloured by ``colouring`` when given."""
    c = colouring or Colouring()
    lines = [
        "digraph rbt {",
        f'  graph [rankdir=TB, ordering=out, nodesep=0.18, ranksep=0.42, fontname="{FONT}", fontsize=12,',
        "         labelloc=t,",
        f"         label=<{_caption(title, c)}>];",
        f'  node [fontname="{FONT}", fontsize=11, penwidth=1.2, fillcolor="{NOT_TICKED}", height=0.36];',
        '  edge [arrowhead=none, color="#555555"];',
    ]
    edges: list[str] = []
    ids: dict[str, str] = {}
    clusters = _clusters(root, c.dynamic)
    open_: list[str] = []  # roots of the clusters now open, outermost first
    stack: list[tuple[PlanNode, str]] = [(root, "0")]
    while stack:  # iterative pre-order (trees may be deep): each cluster's nodes come together
        node, path = stack.pop()
        while open_ and not (path == open_[-1] or path.startswith(open_[-1] + ".")):
            open_.pop()
            lines.append("  }")
        if path in clusters:
            lines += (
                _cluster_open(c, len(ids))
                if clusters[path] == "dynamic"
                else [f'  subgraph cluster_keep{len(ids)} {{ style=invis; label="";']
            )
            open_.append(path)
        nid = f"n{len(ids)}"
        ids[path] = nid
        lines.append(f'    {nid} [{_shape(node.kind)}, fillcolor="{_fill(path, c)}", label={_label(node)}];')
        for i in range(len(node.children) - 1, -1, -1):
            stack.append((node.children[i], f"{path}.{i}"))
    lines += ["  }"] * len(open_)
    for path, nid in ids.items():
        if "." in path:
            edges.append(f"  {ids[path.rsplit('.', 1)[0]]} -> {nid};")
    lines += edges
    lines.append("}")
    return "\n".join(lines) + "\n"


def _clusters(root: PlanNode, dynamic: str | None) -> dict[str, str]:
    """Subtree roots drawn as clusters: the dynamic branch, and its siblings in invisible ones (dot keeps
    the children's order only when they are all clusters)."""
    if dynamic is None or "." not in dynamic:
        return {}
    parent_path = dynamic.rsplit(".", 1)[0]
    parent = root
    for step in parent_path.split(".")[1:]:
        parent = parent.children[int(step)]
    out = {f"{parent_path}.{i}": "keep" for i in range(len(parent.children))}
    out[dynamic] = "dynamic"
    return out


def _cluster_open(c: Colouring, k: int) -> list[str]:
    return [
        f"  subgraph cluster_dynamic{k} {{",
        f'    style="rounded,bold"; color="{DYNAMIC}"; penwidth=3; fontcolor="{DYNAMIC}";',
        f'    fontname="{FONT}"; fontsize=11; labeljust=r;',
        f"    label=<{_html(c.dynamic_label or 'dynamically allocated branch')}>;",
    ]


def _fill(path: str, c: Colouring) -> str:
    if c.statuses is not None:
        return FILL.get(c.statuses.get(path, "INVALID"), NOT_TICKED)
    if c.root_status is not None:
        if path == "0":
            return FILL.get(c.root_status, NOT_TICKED)
        return UNKNOWN
    return NOT_TICKED


def _caption(title: str, c: Colouring) -> str:
    rows = [f"<TR><TD><B>{_html(title)}</B></TD></TR>"] if title else []
    rows += [f'<TR><TD><FONT POINT-SIZE="10">{_html(line)}</FONT></TD></TR>' for line in c.caption]
    if c.statuses is not None or c.root_status is not None:
        rows.append(f"<TR><TD>{_legend(c)}</TD></TR>")
    if not rows:
        return " "
    return '<TABLE BORDER="0" CELLSPACING="1" CELLPADDING="1">' + "".join(rows) + "</TABLE>"


def _legend(c: Colouring) -> str:
    items = [("SUCCESS", FILL["SUCCESS"]), ("FAILURE", FILL["FAILURE"]), ("RUNNING", FILL["RUNNING"])]
    items.append(("not ticked", NOT_TICKED) if c.statuses is not None else ("not recorded", UNKNOWN))
    cells = "".join(
        f'<TD BGCOLOR="{colour}" BORDER="1"><FONT POINT-SIZE="9"> {_html(name)} </FONT></TD>'
        for name, colour in items
    )
    if c.dynamic is not None:
        cells += (
            f'<TD BORDER="2" COLOR="{DYNAMIC}"><FONT POINT-SIZE="9" COLOR="{DYNAMIC}"> dynamic branch '
            "</FONT></TD>"
        )
    return f'<TABLE BORDER="0" CELLSPACING="4" CELLPADDING="2"><TR>{cells}</TR></TABLE>'


def render(dot_text: str, fmt: ImageFormat, *, source: str = "") -> bytes:
    """Run graphviz's ``dot`` to turn DOT text into SVG or PNG bytes.

    Raises :class:`RbtError` (exit 1) when ``dot`` is not installed, with how to get it.
    """
    exe = shutil.which("dot")
    if exe is None:
        raise RbtError(
            Problem(source, message=f"--format {fmt} needs graphviz's 'dot' program, which is not on PATH"),
            hint="install graphviz (Debian/Ubuntu: apt-get install graphviz; macOS: brew install graphviz), "
            "or use --format dot and render the DOT text elsewhere",
        )
    try:
        done = subprocess.run(
            [exe, f"-T{fmt}"],
            input=dot_text.encode("utf-8"),
            capture_output=True,
            timeout=DOT_TIMEOUT_S,
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise RbtError(Problem(source, message=f"'dot' did not finish within {DOT_TIMEOUT_S} s")) from None
    except OSError as e:
        raise RbtError(Problem(source, message=f"'dot' could not be run: {e.strerror}")) from None
    if done.returncode != 0:
        detail = done.stderr.decode("utf-8", "replace").strip().splitlines()
        raise RbtError(
            Problem(source, message=f"'dot' failed (exit {done.returncode}): {detail[0] if detail else ''}")
        )
    return done.stdout
