"""Option decorators shared by several commands."""

import click

from gripcomfort import InputError


def parse_overrides(pairs):
    """`--set key=value` pairs → dict with values parsed as numbers where they look like numbers."""
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--set {pair!r}: expected key=value")
        try:
            parsed = int(value)
        except ValueError:
            try:
                parsed = float(value)
            except ValueError:
                parsed = value
        out[key.strip()] = parsed
    return out


overrides_option = click.option(
    "--set", "overrides", multiple=True, metavar="KEY=VALUE",
    help="Override a model parameter for this run (repeatable), e.g. --set friction_object=0.5.")
mesh_size_option = click.option(
    "--mesh-size", type=float, default=None, metavar="MM",
    help="Target element size of the hand mesh in mm (default 5, the paper's; 8 in CI; "
         "above 10 a finger bone has no interior node to ride on).")
out_option = click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
                          help="Output directory.")
json_option = click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None,
                           help="Also write the results as JSON to this file.")


# `--matrix` takes an optional value: bare `--matrix` means the bundled default matrix.
BUNDLED = "__bundled__"
matrix_option = click.option(
    "--matrix", is_flag=False, flag_value=BUNDLED, default=BUNDLED, metavar="[FILE]",
    help="Matrix file (TOML); bare --matrix or none: the bundled paper design.")


def matrix_options(f):
    """--mesh-size, --case (repeatable), --set (repeatable)."""
    f = overrides_option(f)
    f = click.option("--case", "case_ids", multiple=True, metavar="ID",
                     help="Only this case id (repeatable), e.g. D40-p05-M3-index_middle.")(f)
    return mesh_size_option(f)


def load_matrix(matrix, mesh_size, overrides):
    from gripcomfort.conditions import Matrix

    sets = parse_overrides(overrides)
    if mesh_size is not None:
        if mesh_size <= 0:
            raise InputError(f"--mesh-size {mesh_size}: expected a positive size in mm")
        sets["mesh_size_mm"] = float(mesh_size)
    return Matrix.load(None if matrix in (None, BUNDLED) else matrix, overrides=sets)
