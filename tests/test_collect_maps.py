"""A custom ``--map`` must be a map (issue 26, defect 7): the server refuses anything else, with the
reason, before it creates a database or answers anyone. Through the CLI's ``main`` (a server that
would start fails the test at once rather than serving)."""
from __future__ import annotations

import subprocess

import pytest

from srs_torchrl.envs.pinball_map import PinballMap

PINBALL_CFG = "ball 0.02\ntarget 0.9 0.2 0.04\nstart 0.2 0.9\npolygon 0.4 0.4 0.6 0.4 0.5 0.6\n"


@pytest.fixture
def serve(tmp_path, monkeypatch, capsys):
    """The server command, in-process: a server that would start (it accepted the map) fails the test."""
    from srs_torchrl.collect import server
    from srs_torchrl.collect.__main__ import main

    def started(*args, **kwargs):
        pytest.fail("the server started with this map")

    monkeypatch.setattr(server, "serve", started)

    def run(*args):
        with pytest.raises(SystemExit) as e:
            main(["--port", "0", "--db", str(tmp_path / "db.sqlite"), *args])
        out = capsys.readouterr()
        return subprocess.CompletedProcess(args, e.value.code, out.out, out.err)
    return run


@pytest.mark.parametrize("name,content,message", [
    ("passwd", "root:x:0:0:root:/root:/bin/bash\n", "line 1, column 1: character 'r' is not a layout character"),
    ("simple.cfg", PINBALL_CFG, "line 1, column 1: character 'b' is not a layout character"),
    ("ragged.txt", "wwwww\nw   w\nw  \nwwwww\n", "line 3 has 3 characters, line 1 has 5: expected a rectangular grid"),
    ("walled.txt", "wwwww\nw w w\nwwwww\n", "the goal (line 2, column 4; the last free cell) cannot be reached"),
    ("tabs.txt", "wwwww\nw\t  w\nwwwww\n", "line 2, column 2: character U+0009 is not a layout character"),
    ("one.txt", "www\nw w\nwww\n", "the layout has 1 free cell(s): expected at least two"),
    ("empty.txt", "\n\n", "the layout is empty"),
    ("binary.txt", b"\x89PNG\r\n\x1a\n\x00\x00", "not a text file"),
])
def test_a_four_rooms_map_must_be_a_layout(serve, tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    r = serve("--domain", "fourrooms", "--map", str(path))
    assert r.returncode == 2, r.stdout
    assert f"--map {str(path)!r}" in r.stderr and message in r.stderr, r.stderr
    assert "Open http" not in r.stdout
    assert not (tmp_path / "db.sqlite").exists()  # refused before any database was made


@pytest.mark.parametrize("content,message", [
    ("wwwww\nw   w\nwwwww\n", "not a pinball map file: "),
    ("root:x:0:0:root:/root:/bin/bash\n", "unknown keyword 'root:x:0:0:root:/root:/bin/bash'"),
    ("ball 0.02\ntarget 0.5 0.5 0.04\nstart 0.2 0.9\npolygon 0.4 0.4 0.6 0.4 0.5 0.6\n",
     "the target's centre (0.5, 0.5) is inside an obstacle"),
])
def test_a_pinball_map_must_parse_as_the_map_format(serve, tmp_path, content, message):
    path = tmp_path / "map.cfg"
    path.write_text(content)
    r = serve("--domain", "pinball", "--map", str(path))
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert not (tmp_path / "db.sqlite").exists()


def test_good_custom_maps_are_accepted():
    from srs_torchrl.collect.maps import check_layout

    assert check_layout("wwwww\nw   w\nw w w\nwwwww\n")
    assert check_layout("#####\r\n#   #\r\n#####\r\n")  # '#' walls, Windows line ends
    assert PinballMap.from_text(PINBALL_CFG).n_walls == 0
