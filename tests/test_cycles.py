"""Drive-cycle loader: bundled EPA cycles and strict CSV validation."""

import pytest

from pcs.errors import InputFileError
from pcs.plant.cycles import bundled_cycles, load_cycle


def test_bundled_cycles_match_their_readme():
    assert bundled_cycles() == ["hwfet", "sc03", "udds"]
    sc03 = load_cycle("sc03")
    assert sc03.duration_s == 600.0
    assert sc03.distance_km / 1.609344 == pytest.approx(3.58, abs=0.01)
    assert sc03.speed_kmh.max() / 1.609344 == pytest.approx(54.8, abs=0.05)
    assert load_cycle("UDDS").distance_km / 1.609344 == pytest.approx(7.45, abs=0.01)
    assert load_cycle("hwfet").duration_s == 765.0


def test_csv_by_path(tmp_path):
    f = tmp_path / "mine.csv"
    f.write_text("time_s,speed_kmh\n0,0\n1,10.5\n3,20\n")
    c = load_cycle(f)
    assert c.name == "mine"
    assert c.speed_at(2.0) == pytest.approx(15.25)


@pytest.mark.parametrize(
    "body, line, word",
    [
        ("time_s,speed_kmh\n0,0\n1,abc\n", 3, "speed_kmh"),
        ("time_s,speed_kmh\n0,0\n1,\n", 3, "speed_kmh"),
        ("time_s,speed_kmh\n0,0\n,5\n", 3, "time_s"),
        ("time_s,speed_kmh\n0,0\n1,5\n2,-1\n", 4, "outside 0..250"),
        ("time_s,speed_kmh\n0,0\n2,5\n2,6\n", 4, "does not increase"),
        ("time_s,speed_kmh\n0,0\n2,5\n1,6\n", 4, "does not increase"),
        ("t,v\n0,0\n1,1\n", 1, "header"),
        # issue 14, item 4
        ("time_s,speed_kmh\n0,0\n1,1e20\n", 3, "outside 0..250"),
        ("time_s,speed_kmh\n0,0\n1,1_0\n", 3, "not a number: '1_0'"),
        ("time_s,speed_kmh\n0,0\n1,nan\n", 3, "not a number: 'nan'"),
        ("time_s,speed_kmh\n0,0\n0.05,5\n", 3, "step 0.05 s"),
        ("time_s,speed_kmh\n0,0\n1e-300,5\n", 3, "step 1e-300 s"),
        ("time_s,speed_kmh\n0,0\n1e7,0\n", 3, "outside 0.1..60 s"),
        ("time_s,speed_kmh\n-1,0\n1,0\n", 2, "negative"),
        ("time_s,speed_kmh\n" + "".join(f"{60 * i},0\n" for i in range(602)), 603, "limited to 36000 s"),
        (b"time_s,speed_kmh\n0,0\n1,5\xff\n", 3, "not UTF-8"),
        ("time_s,speed_kmh\n0,0\n1\x0c,5\u2028\n2,x\n", 4, "not a number"),  # \f, U+2028: no new lines
    ],
)
def test_bad_csv_names_file_and_line(tmp_path, body, line, word):
    f = tmp_path / "bad.csv"
    f.write_bytes(body if isinstance(body, bytes) else body.encode())
    with pytest.raises(InputFileError) as ei:
        load_cycle(f)
    msg = str(ei.value)
    assert str(f) in msg and f":{line}:" in msg and word in msg
    assert ei.value.line == line


def test_a_bom_and_crlf_are_accepted(tmp_path):
    f = tmp_path / "bom.csv"
    f.write_bytes(b"\xef\xbb\xbftime_s,speed_kmh\r\n0,0\r\n1,10\r\n")
    c = load_cycle(f)
    assert list(c.speed_kmh) == [0.0, 10.0]


def test_missing_file(tmp_path):
    with pytest.raises(InputFileError) as ei:
        load_cycle(tmp_path / "nope.csv")
    assert "nope.csv" in str(ei.value) and "not found" in str(ei.value)
