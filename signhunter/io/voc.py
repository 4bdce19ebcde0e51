"""Pascal VOC: ``Annotations/*.xml`` beside ``JPEGImages/``, with boxes and no GPS.

A VOC ``bndbox`` holds 1-based pixel indices that include their last pixel, so in the
project's edges ``x1 = xmin - 1, x2 = xmax`` (a box with ``xmin == xmax`` is one pixel wide; the
ARTS reader reads its boxes the same way). ``difficult`` objects become ``ignore`` boxes. The
image is ``JPEGImages/<filename>`` (or the XML's stem with an image suffix when ``filename`` is
absent or names no file there). An ARTS segment has the same layout with GPS in its XML:
:func:`is_voc` tells the two apart by the first XML's ``<Location>``. XML is parsed with
defusedxml (no entity expansion, no external references).
"""

from __future__ import annotations

from pathlib import Path
from xml.etree.ElementTree import Element

from signhunter.io.boxsets import annotation_row, checked_box, finish, frame_row, image_or_problem
from signhunter.io.images import IMAGE_SUFFIXES
from signhunter.io.naming import natural_key
from signhunter.io.problems import SKIPS_FRAME, SKIPS_OBJECT, Problem

ANNOTATIONS_DIR, IMAGES_DIR = "Annotations", "JPEGImages"


def _xmls(folder: Path) -> list[Path]:
    d = folder / ANNOTATIONS_DIR
    return sorted(
        (p for p in d.glob("*") if p.suffix.lower() == ".xml"), key=lambda p: natural_key(p.name)
    )


def _parse(path: Path) -> Element:
    import defusedxml.ElementTree as DET

    return DET.parse(str(path)).getroot()


def is_voc(folder: Path) -> bool:
    """A VOC folder: ``Annotations/`` whose first XML has no camera ``<Location>``."""
    if not (folder / ANNOTATIONS_DIR).is_dir():
        return False
    xmls = _xmls(folder)
    if not xmls:
        return False
    try:
        return _parse(xmls[0]).find("Location") is None
    except Exception:  # a broken first file: the ARTS reader names it
        return False


def _image_for(folder: Path, root: Element, xml: Path) -> Path:
    images = folder / IMAGES_DIR
    name = (root.findtext("filename") or "").strip()
    if name and (images / name).is_file():
        return images / name
    for suffix in IMAGE_SUFFIXES:
        for cand in (xml.stem + suffix, xml.stem + suffix.upper()):
            if (images / cand).is_file():
                return images / cand
    return images / (name or xml.stem + ".jpg")


def read_voc_segment(folder: Path, name: str, verify_images: bool = False):
    """``(frames, annotations, problems)`` of a VOC folder (see the module docstring)."""
    folder = Path(folder)
    problems: list[Problem] = []
    frames, anns = [], []
    for index, xml in enumerate(_xmls(folder)):
        try:
            root = _parse(xml)
        except Exception as err:  # defusedxml's refusals and ParseError alike
            problems.append(
                Problem(
                    str(xml),
                    f"not a readable XML file ({type(err).__name__}: "
                    f"{str(err).splitlines()[0] if str(err) else ''}); left out",
                    "bad-xml",
                    SKIPS_FRAME,
                )
            )
            continue
        image = _image_for(folder, root, xml)
        size = image_or_problem(image, problems)
        if size is None:
            continue
        row = frame_row(name, str(image.relative_to(folder)), index, *size)
        frames.append(row)
        for k, obj in enumerate(root.findall("object")):
            label = (obj.findtext("name") or "").strip()
            what = f"object {k}" + (f" ({label})" if label else "")
            if not label:
                problems.append(
                    Problem(str(xml), f"{what}: no <name>; left out", "missing-label", SKIPS_OBJECT)
                )
                continue
            bb = obj.find("bndbox")
            texts = [
                None if bb is None else bb.findtext(t) for t in ("xmin", "ymin", "xmax", "ymax")
            ]
            try:
                xmin, ymin, xmax, ymax = (float(str(t).strip()) for t in texts)
            except ValueError:
                problems.append(
                    Problem(
                        str(xml),
                        f"{what}: box {texts} is missing or not numeric; left out",
                        "bad-box",
                        SKIPS_OBJECT,
                    )
                )
                continue
            box = checked_box((xmin - 1, ymin - 1, xmax, ymax), size, str(xml), what, problems)
            if box is not None:
                difficult = (obj.findtext("difficult") or "0").strip() in ("1", "true", "True")
                anns.append(annotation_row(row, k, label, box, ignore=difficult))
    return finish(frames, anns, folder, problems, verify_images)
