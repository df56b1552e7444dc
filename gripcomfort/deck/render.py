"""Write a ``Deck`` as Radioss starter and engine files through the Jinja templates.

The templates (``templates/*.j2``) give the order of a deck; every card's columns come from the
layout table in ``cards.py`` through the Jinja globals defined here, so the renderer and the
reader cannot disagree on a column. Output is deterministic and written atomically.
"""

import functools
from importlib import resources
from pathlib import Path

import jinja2
import numpy as np

from gripcomfort.io import write_text

from . import cards as C
from .model import Card

_ROWS_PER_LEGEND = 50  # a column ruler every so many mesh rows keeps big blocks readable


# --- one card -> text (the Jinja globals) -----------------------------------------------------
def format_card(card):
    """A starter card as text (no trailing newline). Unknown value names are an error, so that a
    misspelt field cannot silently become a blank (= default) one."""
    lay = C.LAYOUTS.get(C.canonical(card.keyword))
    if lay is None or lay.mesh or lay.engine:
        raise ValueError(f"{card.keyword}: not a starter card of the layout table")
    where = f"{lay.keyword}/{card.id}"
    out = [lay.keyword]
    if lay.has_id:
        if card.id is None:
            raise ValueError(f"{where}: the card needs an id")
        out[0] += "/" + _field(C.I("id"), card.id, where).strip()
    if lay.title:
        if card.title.startswith(("#", "/")):  # would read back as a comment or a card header
            raise ValueError(f"{where}: a title cannot start with '#' or '/': {card.title!r}")
        out.append(_field(C.A("title", 100, "<"), card.title, where).rstrip())
    _known(card.values, [f for ln in lay.lines for f in ln.fields], where)
    filled = _filled(card.values, lay)
    for ln in lay.lines:
        if ln.when is None or ln.when(filled):
            out += [C.format_legend(ln.fields), _line(ln.fields, card.values, where)]
    if lay.groups:
        group_lines, labels_of = lay.groups
        labels = labels_of(filled)
        if labels is None or [it.get("dof") for it in card.items] != list(labels):
            raise ValueError(f"{where}: joint Type {card.values.get('Type')} takes degree-of-freedom groups "
                             f"{labels}, got {[it.get('dof') for it in card.items]}")
        for item in card.items:
            _known({k: v for k, v in item.items() if k != "dof"}, [f for ln in group_lines for f in ln.fields],
                   where)
            out.append(f"# degree of freedom {item['dof']}")
            for ln in group_lines:
                out += [C.format_legend(ln.fields), _line(ln.fields, item, where)]
    elif card.items and not lay.rows:
        raise ValueError(f"{where}: the card has no repeated rows, got {len(card.items)} items")
    if lay.rows:
        out += _rows(lay, card.items, where)
    return "\n".join(out)


def _known(values, fields, where):
    unknown = sorted(set(values) - {f.name for f in fields if f.name})
    if unknown:
        raise ValueError(f"{where}: no field named {', '.join(unknown)} in this card")


def _filled(values, lay):
    """Values with blanks as the reader would see them (conditions test numbers, not None)."""
    out = {}
    for ln in lay.lines:
        for f in ln.fields:
            if f.name:
                v = values.get(f.name)
                out[f.name] = v if v is not None else ("" if f.kind == "a" else 0)
    return out


def _rows(lay, items, where):
    if lay.per_line > 1:
        f = lay.rows[0]
        out = [C.format_legend(lay.rows * min(lay.per_line, max(len(items), 1)))]
        for k in range(0, len(items), lay.per_line):
            out.append("".join(_field(f, v, where) for v in items[k:k + lay.per_line]))
        return out
    names = [f.name for f in lay.rows if f.kind != "x"]
    out = [C.format_legend(lay.rows)]
    for item in items:
        if len(item) != len(names):
            raise ValueError(f"{where}: a row has {len(item)} values, the card's rows have {names}")
        out.append(_line(lay.rows, dict(zip(names, item)), where))
    return out


def _line(fields, values, where):
    return "".join(_field(f, values.get(f.name) if f.name else None, where) for f in fields).rstrip()


def _field(f, value, where):
    try:
        return C.format_field(f, value)
    except (ValueError, TypeError) as e:
        raise ValueError(f"{where} field {f.name}: {e}") from None


def format_nodes(node_ids, node_x):
    lay = C.LAYOUTS["/NODE"]
    lines = ["/NODE"]
    ff = C.format_float
    legend = C.format_legend(lay.rows)
    node_ids = np.asarray(node_ids, dtype=np.int64)
    _check_fits(node_ids, "/NODE")
    for k, (i, (x, y, z)) in enumerate(zip(node_ids.tolist(), np.asarray(node_x, dtype=np.float64).tolist())):
        if k % _ROWS_PER_LEGEND == 0:
            lines.append(legend)
        lines.append("%10d" % i + ff(x) + ff(y) + ff(z))
    return "\n".join(lines)


def format_elements(block):
    lay = C.element_layout(block.kind)
    lines = [f"{lay.keyword}/{block.part}"]
    legend = C.format_legend(lay.rows)
    names = C.node_fields(block.kind)
    if block.nodes.shape != (len(block.ids), len(names)):
        raise ValueError(f"{lay.keyword}/{block.part}: nodes must be ({len(block.ids)}, {len(names)}), "
                         f"got {block.nodes.shape}")
    table = np.column_stack([block.ids, block.nodes]).astype(np.int64)
    _check_fits(table, f"{lay.keyword}/{block.part}")
    fmt = "%10d" * table.shape[1]  # I10 columns, width checked above
    # fields after the nodes (blanks, Phi, Thick): values per element, or None = left blank
    after = [(f, block.extra[f.name].tolist() if f.name in block.extra else None)
             for f in lay.rows[1 + len(names):]]
    ff = C.format_float
    for k, row in enumerate(table.tolist()):
        if k % _ROWS_PER_LEGEND == 0:
            lines.append(legend)
        text = fmt % tuple(row)
        if after:
            text += "".join(" " * f.width if vals is None else ff(vals[k], f.width) for f, vals in after)
        lines.append(text.rstrip())
    return "\n".join(lines)


def _check_fits(ints, where, width=10):
    if ints.size and (ints.max() >= 10**width or ints.min() <= -(10 ** (width - 1))):
        raise ValueError(f"{where}: an id does not fit {width} columns")


def format_mesh(deck):
    """The node block and every element block (what goes into the shared include file)."""
    parts = [format_nodes(deck.node_ids, deck.node_x)] if deck.node_count else []
    parts += [format_elements(b) for b in deck.elements]
    return "\n".join(parts)


def format_engine_card(card):
    """An engine card: header with its arguments, then the values blank-separated."""
    head = card.keyword.upper().rstrip("/")
    lay = _engine_layout(head)
    unknown = sorted(set(card.values) - set(lay.free) - set(lay.args))
    if unknown:
        raise ValueError(f"{head}: no value named {', '.join(unknown)} in this engine card")
    for name in lay.args:
        if name == "name":
            head += f"/{card.title}"
        elif name == "id" and card.id is not None:
            head += f"/{card.id}"
        elif name in card.values:
            head += f"/{card.values[name]}"
    values = [card.values[n] for n in lay.free if n in card.values]
    text = head
    if values:
        text += "\n" + " ".join(str(v) if isinstance(v, int) else C.format_float(v).strip() for v in values)
    return text


def _engine_layout(keyword):
    if keyword in C.ENGINE_LAYOUTS and not C.ENGINE_LAYOUTS[keyword].prefix:
        return C.ENGINE_LAYOUTS[keyword]
    top = "/" + keyword.strip("/").split("/")[0]
    if top in C.ENGINE_LAYOUTS and C.ENGINE_LAYOUTS[top].prefix:
        return C.ENGINE_LAYOUTS[top]
    raise ValueError(f"{keyword}: not an engine card of the layout table")


# --- templates ---------------------------------------------------------------------------------
def _template_root():
    try:
        root = resources.files("gripcomfort.templates")
        if root.joinpath("starter.rad.j2").is_file():
            return root
    except ModuleNotFoundError:  # source tree on PYTHONPATH, package not installed
        pass
    return Path(__file__).resolve().parents[2] / "templates"


@functools.cache
def environment():
    root = _template_root()

    def load(name):
        path = root.joinpath(name)
        return path.read_text() if path.is_file() else None

    env = jinja2.Environment(loader=jinja2.FunctionLoader(load), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                             autoescape=False)
    env.globals.update(format_card=format_card, format_mesh=format_mesh,
                       format_engine_card=format_engine_card)
    return env


def render_text(deck, case_id, mesh_include=None, shared_mesh=None, with_mesh=True):
    """(starter, engine, mesh) texts; mesh is None when the mesh is written inline (or not
    asked for: `with_mesh` False).

    With `shared_mesh` (a Deck of nodes and elements only, e.g. one hand model) the include file
    holds that mesh and the deck's own nodes and elements stay inline in the starter.
    """
    env = environment()
    begin = Card("/BEGIN", values={
        "Runname": case_id, "Invers": deck.invers,
        "in_mass": deck.input_units[0], "in_length": deck.input_units[1], "in_time": deck.input_units[2],
        "work_mass": deck.units[0], "work_length": deck.units[1], "work_time": deck.units[2]})
    engine = [_run_named(c, case_id) for c in deck.engine]
    if shared_mesh is not None and not mesh_include:
        raise ValueError("a shared mesh needs the name of its include file")
    inline = (deck.node_count or deck.elements) and (shared_mesh is not None or not mesh_include)
    ctx = dict(deck=deck, begin=begin, engine=engine, mesh_include=mesh_include, case_id=case_id,
               inline_mesh=inline)
    starter = env.get_template("starter.rad.j2").render(ctx)
    engine_text = env.get_template("engine.rad.j2").render(ctx)
    mesh = None
    if mesh_include and with_mesh:
        mesh_deck = deck if shared_mesh is None else shared_mesh
        mesh = env.get_template("mesh.rad.j2").render(dict(ctx, deck=mesh_deck))
    return starter, engine_text, mesh


def _run_named(card, case_id):
    """/RUN carries the run name, which must be the case id of the files."""
    if card.keyword != "/RUN":
        return card
    return Card(card.keyword, card.id, case_id, dict(card.values), list(card.items))


def render(deck, out_dir, case_id, mesh_include=None, shared_mesh=None, write_mesh=True):
    """Write ``<case_id>_0000.rad``, ``<case_id>_0001.rad`` (and the mesh include) into `out_dir`.

    Parameters
    ----------
    deck : Deck
    out_dir : directory of the case files.
    case_id : run name; also written as the /BEGIN run name and the /RUN name.
    mesh_include : path of the shared mesh file relative to `out_dir` (e.g. ``../mesh/p50.inc``);
        None writes the mesh into the starter.
    shared_mesh : Deck of nodes and elements to write into the include instead of the deck's
        own mesh, which then stays inline (see `render_text`).
    write_mesh : False if the caller knows the include holds this mesh already (it is then
        neither rendered nor read).

    Returns
    -------
    list of the paths written (the mesh include is rewritten only when its content changed).
    """
    out_dir = Path(out_dir)
    starter, engine, mesh = render_text(deck, case_id, mesh_include, shared_mesh, write_mesh)
    paths = [out_dir / f"{case_id}_0000.rad", out_dir / f"{case_id}_0001.rad"]
    write_text(paths[0], starter)
    write_text(paths[1], engine)
    if mesh_include:
        mpath = out_dir / mesh_include
        if mesh is not None and not (mpath.is_file() and mpath.read_text() == mesh):
            write_text(mpath, mesh)
        paths.append(mpath)
    return paths
