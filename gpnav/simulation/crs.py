"""Linear units of a file's coordinate system, from its WKT or its GeoTIFF GeoKeys.

LAS files declare their coordinate system as OGC WKT or as GeoKeys (the GeoTIFF keys, in VLRs);
GeoTIFFs as GeoKeys. gpnav needs only how many metres a unit is, horizontally and vertically:

- WKT (1 and 2, ESRI's too) carries each unit's conversion factor beside its name
  (``UNIT["US survey foot",0.3048006096...]``): the projected system's unit is the horizontal
  one, a compound system's vertical part gives the vertical one.
- GeoKeys name units by EPSG unit code (``ProjLinearUnitsGeoKey``, ``VerticalUnitsGeoKey``;
  9001 metre, 9002 international foot, 9003 US survey foot, ...). A system given only by its EPSG
  code (``ProjectedCSTypeGeoKey``) names its unit through the EPSG database: the UTM families and
  a few national grids in metres are known here, any other code needs pyproj (``pip install
  pyproj``), which carries that database.

The vertical unit is the horizontal one unless declared apart; a file that declares no system is
in metres. Geographic (degree) coordinates are refused: a terrain needs a projected system.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from gpnav.errors import InputError

# EPSG unit codes: metres per unit
UNIT_CODES: dict[int, tuple[str, float]] = {
    9001: ("metre", 1.0),
    9002: ("foot", 0.3048),
    9003: ("US survey foot", 1200 / 3937),
    9005: ("Clarke's foot", 0.3047972654),
    9014: ("fathom", 1.8288),
    9030: ("nautical mile", 1852.0),
    9036: ("kilometre", 1000.0),
    9070: ("British foot (1865)", 0.30480083333333),
    9080: ("Indian foot", 0.30479951024815),
    9093: ("statute mile", 1609.344),
    9096: ("yard", 0.9144),
}
# EPSG projected systems known to be in metres (first, last code)
METRE_CRS = (
    (32601, 32660),  # WGS 84 / UTM north
    (32701, 32760),  # WGS 84 / UTM south
    (26901, 26923),  # NAD83 / UTM
    (26701, 26722),  # NAD27 / UTM
    (25828, 25838),  # ETRS89 / UTM
    (6328, 6348),  # NAD83(2011) / UTM
    (28348, 28358),  # GDA94 / MGA
    (7846, 7859),  # GDA2020 / MGA
    (3857, 3857),  # web mercator
    (2154, 2154),  # RGF93 / Lambert-93
    (27700, 27700),  # British National Grid
    (3035, 3035),  # ETRS89 / LAEA Europe
    (5070, 5070),  # NAD83 / CONUS Albers
    (2056, 2056),  # CH1903+ / LV95
)
KEY_MODEL, KEY_PROJECTED, KEY_LINEAR, KEY_LINEAR_SIZE, KEY_VERTICAL = 1024, 3072, 3076, 3077, 4099
USER_DEFINED = 32767


@dataclass(frozen=True)
class Units:
    """Metres per horizontal and per vertical unit, their names, and where they were read."""

    horizontal_m: float = 1.0
    vertical_m: float = 1.0
    horizontal: str = "metre"
    vertical: str = "metre"
    source: str = "none declared (metres)"
    crs: str = ""

    def describe(self) -> dict[str, object]:
        return {
            "horizontal": self.horizontal,
            "horizontal_m": self.horizontal_m,
            "vertical": self.vertical,
            "vertical_m": self.vertical_m,
            "source": self.source,
            "crs": self.crs,
        }


# ---------------------------------------------------------------------------------------------
# WKT

_TOKEN = re.compile(r'\s*(?:"((?:[^"]|"")*)"|([\[\(])|([\]\)])|(,)|([^\s,\[\]\(\)"]+))')


def _parse_wkt(text: str) -> list:
    """WKT as nested ``[keyword, arg, ...]`` lists (quoted strings as str, numbers as str)."""
    tokens = []
    pos = 0
    text = text.strip().rstrip("\0")
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise ValueError(f"unexpected {text[pos : pos + 20]!r}")
        pos = m.end()
        if m.group(0).strip():
            tokens.append(m)
    stack: list[list] = [["ROOT"]]
    for i, m in enumerate(tokens):
        quoted, opening, closing, _, word = m.groups()
        if opening:
            continue
        if closing:
            if len(stack) < 2:
                raise ValueError("unbalanced brackets")
            node = stack.pop()
            stack[-1].append(node)
        elif word is not None:
            nxt = tokens[i + 1].group(2) if i + 1 < len(tokens) else None
            if nxt:
                stack.append([word.upper()])
            else:
                stack[-1].append(word)
        elif quoted is not None:
            stack[-1].append(quoted.replace('""', '"'))
    if len(stack) != 1 or len(stack[0]) < 2:
        raise ValueError("unbalanced brackets or empty")
    return stack[0][1]


def _children(node: list, *names: str) -> list[list]:
    return [c for c in node[1:] if isinstance(c, list) and c[0] in names]


def _node_unit(node: list) -> tuple[str, float] | None:
    """The length unit of a CRS node: a direct UNIT/LENGTHUNIT child, else one on an AXIS."""
    units = _children(node, "UNIT", "LENGTHUNIT")
    for axis in _children(node, "AXIS"):
        units += _children(axis, "UNIT", "LENGTHUNIT")
    for unit in units:
        name, factor = str(unit[1]), float(unit[2])
        if factor > 0:
            return name, factor
    return None


_HORIZONTAL = ("PROJCS", "PROJCRS", "PROJECTEDCRS", "LOCAL_CS", "ENGCRS", "ENGINEERINGCRS")
_GEOGRAPHIC = ("GEOGCS", "GEOGCRS", "GEOGRAPHICCRS", "GEODCRS", "GEODETICCRS", "GEOCCS")
_VERTICAL = ("VERT_CS", "VERTCRS", "VERTICALCRS")


def units_from_wkt(text: str) -> Units:
    """The units a WKT coordinate system declares (module docstring); ``ValueError`` when the
    WKT cannot be parsed or gives no length unit, ``InputError`` for geographic coordinates."""
    root = _parse_wkt(text)
    parts = [root]
    if root[0] in ("COMPD_CS", "COMPOUNDCRS"):
        parts = [c for c in root[1:] if isinstance(c, list)]
    horizontal = next((p for p in parts if p[0] in _HORIZONTAL), None)
    vertical = next((p for p in parts if p[0] in _VERTICAL), None)
    if horizontal is None:
        if any(p[0] in _GEOGRAPHIC for p in parts):
            raise InputError(
                "coordinates are geographic (degrees); reproject to a projected system"
            )
        raise ValueError(f"no projected coordinate system in a {root[0]}")
    h = _node_unit(horizontal)
    if h is None:
        raise ValueError(f"{horizontal[0]} without a length unit")
    v = _node_unit(vertical) if vertical is not None else None
    v = v or h
    return Units(h[1], v[1], h[0], v[0], "WKT", str(horizontal[1]))


# ---------------------------------------------------------------------------------------------
# GeoKeys


def _unit_code(code: int, what: str) -> tuple[str, float]:
    if code not in UNIT_CODES:
        raise InputError(f"{what} unit code {code} is not a length unit gpnav knows")
    return UNIT_CODES[code]


def _epsg_unit(code: int) -> tuple[str, float]:
    """The horizontal unit of EPSG projected system ``code`` (module docstring)."""
    if any(lo <= code <= hi for lo, hi in METRE_CRS):
        return "metre", 1.0
    try:
        import pyproj
    except ImportError:
        raise InputError(
            f"declares EPSG:{code} without its unit; gpnav needs pyproj to look that unit up "
            "(pip install pyproj)"
        ) from None
    try:
        axis = pyproj.CRS.from_epsg(code).axis_info[0]
    except pyproj.exceptions.CRSError as exc:
        raise InputError(f"EPSG:{code}: {exc}") from None
    return axis.unit_name, float(axis.unit_conversion_factor)


def units_from_geokeys(keys: dict[int, int], doubles: dict[int, float] | None = None) -> Units:
    """The units GeoKeys declare: ``keys`` maps a key id to its short value, ``doubles`` a key
    id to its double value (module docstring)."""
    doubles = doubles or {}
    model = keys.get(KEY_MODEL)
    if model in (2, 3):
        raise InputError("coordinates are geographic (degrees); reproject to a projected system")
    crs = f"EPSG:{keys[KEY_PROJECTED]}" if 1024 <= keys.get(KEY_PROJECTED, 0) < 32767 else ""
    if KEY_LINEAR in keys and keys[KEY_LINEAR] == USER_DEFINED and KEY_LINEAR_SIZE in doubles:
        h = ("user-defined unit", float(doubles[KEY_LINEAR_SIZE]))
    elif KEY_LINEAR in keys:
        h = _unit_code(keys[KEY_LINEAR], "ProjLinearUnitsGeoKey")
    elif crs:
        h = _epsg_unit(keys[KEY_PROJECTED])
    elif KEY_VERTICAL not in keys:
        return Units(source="GeoKeys without units (metres)")
    else:
        h = ("metre", 1.0)
    v = _unit_code(keys[KEY_VERTICAL], "VerticalUnitsGeoKey") if KEY_VERTICAL in keys else h
    return Units(h[1], v[1], h[0], v[0], "GeoKeys", crs)


def parse_geokey_directory(
    directory: list[int], doubles: list[float] | None = None
) -> tuple[dict[int, int], dict[int, float]]:
    """A GeoKeyDirectory (4 header shorts, then id, location, count, value per key) as short-
    valued and double-valued keys (location 34736 indexes ``doubles``)."""
    shorts: dict[int, int] = {}
    dbl: dict[int, float] = {}
    entries = directory[4 : 4 + 4 * int(directory[3])] if len(directory) >= 4 else []
    for i in range(0, len(entries) - 3, 4):
        key, location, _count, value = (int(v) for v in entries[i : i + 4])
        if location == 0:
            shorts[key] = value
        elif location == 34736 and doubles is not None and value < len(doubles):
            dbl[key] = float(doubles[value])
    return shorts, dbl
