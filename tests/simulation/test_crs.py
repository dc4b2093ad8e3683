"""Units of coordinate systems as files declare them: WKT 1 and 2 (compound or not), GeoKeys by
EPSG unit code, a system named only by its EPSG code; degrees refused."""

from __future__ import annotations

import importlib.util

import pytest
from terrain_files import US_FOOT, WKT_FTUS

from gpnav.errors import InputError
from gpnav.simulation.crs import units_from_geokeys, units_from_wkt

WKT2_FTUS = (
    'PROJCRS["NAD83 / New York Long Island (ftUS)",BASEGEOGCRS["NAD83",DATUM["North American '
    'Datum 1983",ELLIPSOID["GRS 1980",6378137,298.257222101,LENGTHUNIT["metre",1]]],'
    'ANGLEUNIT["degree",0.0174532925199433]],CONVERSION["SPCS83 New York Long Island zone",'
    'METHOD["Lambert Conic Conformal (2SP)"],PARAMETER["False easting",300000,'
    'LENGTHUNIT["metre",1]]],CS[Cartesian,2],AXIS["easting (X)",east,ORDER[1],'
    'LENGTHUNIT["US survey foot",0.304800609601219]],AXIS["northing (Y)",north,ORDER[2],'
    'LENGTHUNIT["US survey foot",0.304800609601219]],ID["EPSG",2263]]'
)


def test_wkt1_compound_in_us_survey_feet() -> None:
    u = units_from_wkt(WKT_FTUS)
    assert (u.horizontal, u.vertical, u.source) == ("US survey foot", "US survey foot", "WKT")
    assert u.horizontal_m == pytest.approx(US_FOOT, rel=1e-12)


def test_wkt2_takes_the_axes_unit_not_a_parameter_unit() -> None:
    u = units_from_wkt(WKT2_FTUS)
    assert u.horizontal == "US survey foot" and u.vertical_m == pytest.approx(US_FOOT)


def test_wkt_with_metre_heights_under_feet() -> None:
    wkt = WKT_FTUS.replace('VERT_CS["NAVD88 height (ftUS)"', 'VERT_CS["NAVD88 height"')
    wkt = wkt.replace(
        'UNIT["US survey foot",0.304800609601219,AUTHORITY["EPSG","9003"]]]]', 'UNIT["metre",1]]]'
    )
    u = units_from_wkt(wkt)
    assert (u.horizontal, u.vertical, u.vertical_m) == ("US survey foot", "metre", 1.0)


def test_geokeys_units_and_geographic_refusal() -> None:
    assert units_from_geokeys({3076: 9002}).horizontal_m == 0.3048
    assert units_from_geokeys({3072: 32633}).horizontal == "metre"
    user = units_from_geokeys({3076: 32767}, {3077: 0.5})
    assert user.horizontal_m == user.vertical_m == 0.5
    with pytest.raises(InputError, match="geographic"):
        units_from_geokeys({1024: 2, 2048: 4326})
    with pytest.raises(InputError, match="geographic"):
        units_from_wkt('GEOGCS["WGS 84",DATUM["WGS_1984"],UNIT["degree",0.0174532925199433]]')


@pytest.mark.skipif(importlib.util.find_spec("pyproj") is not None, reason="pyproj installed")
def test_an_epsg_code_alone_outside_the_known_metre_systems_asks_for_pyproj() -> None:
    with pytest.raises(InputError, match=r"EPSG:2263 without its unit.*pip install pyproj"):
        units_from_geokeys({3072: 2263})
