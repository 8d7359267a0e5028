"""A real server on loopback answers its own Host only, and takes changes from its own pages only
(issue 26, defects 5 and 6): DNS rebinding and cross-site requests are refused with 403 and store
nothing; ``--allow-host`` names a deployment's host; ``--host 0.0.0.0`` warns and lists the URLs."""
from __future__ import annotations

import re
import sqlite3
import subprocess
import sys
from urllib.parse import urlsplit

import pytest

httpx = pytest.importorskip("httpx")
pytest.importorskip("uvicorn")

from srs_torchrl.collect import SubmissionStore, create_app, make_task  # noqa: E402
from srs_torchrl.collect.server import running  # noqa: E402


def counts(db) -> tuple[int, int]:
    """(participants, submissions) in the database file."""
    con = sqlite3.connect(db)
    try:
        return tuple(con.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0] for t in ("participants", "submissions"))
    finally:
        con.close()


@pytest.fixture
def server(tmp_path):
    store = SubmissionStore(tmp_path / "db.sqlite")
    with running(create_app(make_task("fourrooms"), store)) as url:
        yield url, store


def test_a_foreign_host_is_refused_and_stores_nothing(server):
    url, store = server
    port = urlsplit(url).port
    for host in (f"evil.example:{port}", "evil.example", f"127.0.0.1.evil.example:{port}"):  # DNS rebinding
        r = httpx.post(url + "api/participants", headers={"host": host})
        assert r.status_code == 403, r.text
        assert "not to the host" in r.json()["detail"] and "--allow-host" in r.json()["detail"]
        assert httpx.get(url, headers={"host": host}).status_code == 403
    assert counts(store.path) == (0, 0)
    for host in (f"127.0.0.1:{port}", f"localhost:{port}"):  # its own names
        assert httpx.post(url + "api/participants", headers={"host": host}).status_code == 201
    assert counts(store.path) == (2, 0)


def test_a_cross_site_page_cannot_create_participants_or_submit(server):
    url, store = server
    pid = httpx.post(url + "api/participants").json()["participant"]  # no Origin: not a browser's cross-site call
    # What a cross-site page can do without CORS: a form POST to /start, no-cors fetches.
    form = httpx.post(url + "start", headers={"origin": "https://evil.example", "sec-fetch-site": "cross-site",
                                              "content-type": "application/x-www-form-urlencoded"},
                      follow_redirects=False)
    assert form.status_code == 403 and "https://evil.example" in form.json()["detail"]
    for headers in ({"origin": "https://evil.example"}, {"origin": "null"}, {"sec-fetch-site": "cross-site"},
                    {"origin": url.rstrip("/").replace(str(urlsplit(url).port), "1")}):  # another local port
        assert httpx.post(url + "api/participants", headers=headers).status_code == 403, headers
        r = httpx.post(url + "api/submissions", headers=headers,
                       json={"participant": pid, "subgoals": [{"row": 6, "col": 2}]})
        assert r.status_code == 403 and "refused" in r.json()["detail"], headers
    assert counts(store.path) == (1, 0)
    # The server's own page (same origin) still works.
    own = {"origin": url.rstrip("/"), "sec-fetch-site": "same-origin"}
    assert httpx.post(url + "api/submissions", headers=own,
                      json={"participant": pid, "subgoals": [{"row": 6, "col": 2}]}).status_code == 201
    assert counts(store.path) == (1, 1)


def serve(tmp_path, *args):
    """Starts ``python -m srs_torchrl.collect`` with ``args``; returns the process and the lines it printed."""
    p = subprocess.Popen([sys.executable, "-m", "srs_torchrl.collect", "--port", "0", "--db",
                          str(tmp_path / "db.sqlite"), *args],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    while not lines or "Ctrl-C" not in lines[-1]:
        line = p.stdout.readline()
        assert line or p.poll() is None, p.stderr.read()
        lines.append(line)
    return p, lines


def test_allow_host_names_a_deployment_behind_a_proxy(tmp_path):
    p, lines = serve(tmp_path, "--allow-host", "study.example.org")
    try:
        url = re.search(r"http://\S+/", lines[-1]).group(0)
        proxied = {"host": "study.example.org", "origin": "https://study.example.org"}  # as a proxy passes it on
        assert httpx.post(url + "api/participants", headers=proxied).status_code == 201
        assert httpx.post(url + "api/participants", headers={"host": "other.example.org"}).status_code == 403
        # A proxy that passes its own Host on: the participants' pages are still on the public name.
        assert httpx.post(url + "api/participants", headers={"origin": "https://study.example.org"}).status_code == 201
        assert httpx.post(url + "api/participants", headers={"origin": "https://other.example.org"}).status_code == 403
    finally:
        p.terminate()
        p.wait(timeout=30)
    assert counts(tmp_path / "db.sqlite") == (2, 0)


def test_listening_on_every_interface_warns_and_prints_the_urls(tmp_path):
    p, lines = serve(tmp_path, "--host", "0.0.0.0")
    try:
        urls = re.findall(r"http://\S+/", "".join(lines))
        assert urls[0].startswith("http://127.0.0.1:")
        port = urlsplit(urls[0]).port
        assert all(urlsplit(u).port == port for u in urls)
        # The server answers at every URL it printed (loopback and this machine's addresses).
        for u in urls:
            assert httpx.post(u + "api/participants").status_code == 201, u
    finally:
        p.terminate()
        _, err = p.communicate(timeout=30)
    assert "WARNING: --host 0.0.0.0 listens on every network interface" in err and "reverse proxy" in err
    assert counts(tmp_path / "db.sqlite") == (len(urls), 0)


def test_loopback_prints_no_warning(tmp_path):
    p, lines = serve(tmp_path)
    p.terminate()
    _, err = p.communicate(timeout=30)
    assert "WARNING" not in err and len(re.findall(r"http://\S+/", "".join(lines))) == 1
