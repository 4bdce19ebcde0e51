"""``signhunter export``: a signs table to GeoJSON, CSV, GeoPackage or KML (by the suffix)."""

from __future__ import annotations

import typer

from signhunter.cli.common import handle_errors, stderr_console


def register(app: typer.Typer) -> None:
    app.command("export")(export_command)


@handle_errors
def export_command(
    signs: str = typer.Argument(
        "-", help="The signs (or changes) table (Parquet); '-' reads a signs table from stdin."
    ),
    output: str = typer.Option(
        ...,
        "-o",
        "--output",
        show_default=False,
        help="The file to write; its suffix picks the format: .geojson, .csv, .gpkg or .kml.",
    ),
) -> None:
    """Export signs for a GIS: GeoJSON, CSV, GeoPackage or KML.

    A changes table (from [bold]changes[/]) exports the same way: one point per change at its
    lat/lon (the new position, the old one of a removed sign), every other column a property.
    """
    from signhunter.changes.export import export_kind
    from signhunter.export.writer import export_format, export_signs
    from signhunter.tables import read_table

    export_format(output)  # an unknown suffix fails before any reading
    kind = export_kind(signs)  # a changes table (signhunter changes) exports the same way
    df = read_table(signs, kind)
    fmt = export_signs(df, output)
    what = "signs" if kind == "signs" else "changes"
    stderr_console().print(f"export: {len(df)} {what} -> {output} ({fmt})")
