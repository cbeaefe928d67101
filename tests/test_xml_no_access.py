"""The mission XML parser reaches neither the network nor the file system,
whatever the document asks: a DTD or a parameter entity on a URL, external
entities (http: and file:), XInclude, schema-location hints, a stylesheet
PI. A loopback HTTP server counts the requests (zero allowed) and a secret
file's contents must not appear anywhere. Each hostile document is tried
through `planner validate` and, past the DOCTYPE refusal, straight through
the hardened parser and the schema (defence in depth). Control runs with an
unhardened parser show that the server and the secret would catch a leak.
"""
from __future__ import annotations

import subprocess
import sys
import threading
import urllib.request
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from lxml import etree

from planner.errors import MissionFileError
from planner.mission.xmlio import _hardened_parser, _schema, load_mission

from .support import ROOT

SECRET = "TOP-SECRET-7f3a9c"
BODY = """  <home lat="43.46223" lon="1.27289" alt="185"/>
  <waypoints>
    <waypoint name="HOME" x="0" y="0" alt="0"/>
    <waypoint name="SB" x="-200" y="120" alt="80"/>
    <waypoint name="S1" x="-320" y="300" alt="80"/>
    <waypoint name="S2" x="0" y="700" alt="80"/>
  </waypoints>
  <fleet>
    <aircraft name="red" sysid="1" type="fixedwing" standby="SB" cruise_speed="15"/>
  </fleet>
  <tasks>
    <survey name="Z" corner1="S1" corner2="S2" spacing="80" priority="1" aircraft_type="fixedwing"/>
  </tasks>
"""


@pytest.fixture
def server():
    """A loopback HTTP server that serves a harmless DTD and records every request."""
    hits: list[str] = []

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):   # noqa: N802 (http.server's name)
            hits.append(self.path)
            body = f'<!ENTITY leak "{SECRET}">'.encode()
            self.send_response(200)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}", hits
    finally:
        httpd.shutdown()
        httpd.server_close()


def hostile_documents(url: str, secret_uri: str) -> dict[str, str]:
    head = '<?xml version="1.0" encoding="UTF-8"?>\n'
    return {
        "dtd_url": head + f'<!DOCTYPE mission SYSTEM "{url}/m.dtd">\n<mission name="a">\n{BODY}</mission>\n',
        "parameter_entity": head + f'<!DOCTYPE mission [\n<!ENTITY % p SYSTEM "{url}/p.dtd">\n%p;\n]>\n'
                            f'<mission name="&leak;">\n{BODY}</mission>\n',
        "entity_http": head + f'<!DOCTYPE mission [<!ENTITY e SYSTEM "{url}/e.txt">]>\n'
                       f'<mission name="a">&e;\n{BODY}</mission>\n',
        "entity_file": head + f'<!DOCTYPE mission [<!ENTITY e SYSTEM "{secret_uri}">]>\n'
                       f'<mission name="a">&e;\n{BODY}</mission>\n',
        "xinclude_http": head + '<mission name="a" xmlns:xi="http://www.w3.org/2001/XInclude">\n'
                         f'<xi:include href="{url}/x.xml" parse="text"/>\n{BODY}</mission>\n',
        "xinclude_file": head + '<mission name="a" xmlns:xi="http://www.w3.org/2001/XInclude">\n'
                         f'<xi:include href="{secret_uri}" parse="text"/>\n{BODY}</mission>\n',
        "schema_location": head + '<mission name="a" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
                           f'xsi:noNamespaceSchemaLocation="{url}/m.xsd">\n{BODY}</mission>\n',
        "stylesheet_pi": head + f'<?xml-stylesheet type="text/xsl" href="{url}/s.xsl"?>\n'
                         f'<mission name="a">\n{BODY}</mission>\n',
    }


@pytest.fixture
def documents(server, tmp_path):
    url, hits = server
    secret = tmp_path / "secret.txt"
    secret.write_text(SECRET)
    docs = {}
    for name, text in hostile_documents(url, secret.as_uri()).items():
        path = tmp_path / f"{name}.xml"
        path.write_text(text)
        docs[name] = path
    return docs, hits


def test_the_server_and_the_secret_would_catch_a_leak(server, documents):
    """Controls: a plain fetch is counted; an unhardened parser reads the
    network DTD and the file entity. Without these, zero would prove nothing."""
    url, hits = server
    docs, _ = documents
    urllib.request.urlopen(f"{url}/control", timeout=10).read()
    assert hits == ["/control"]
    careless = etree.XMLParser(resolve_entities=True, no_network=False, load_dtd=True)
    root = etree.fromstring(docs["entity_file"].read_bytes(), careless)
    assert SECRET.encode() in etree.tostring(root)
    # (libxml2 2.13 and later have no HTTP client at all, so a careless parser
    # cannot fetch the DTD here either; older ones would, and the server would count it.)


def test_validate_never_fetches_nor_reads_what_a_document_names(documents):
    docs, hits = documents
    for name, path in docs.items():
        r = subprocess.run([sys.executable, "-m", "planner", "validate", str(path)], cwd=ROOT,
                           capture_output=True, text=True, timeout=60)
        assert "Traceback" not in r.stderr, (name, r.stderr)
        assert SECRET not in r.stdout + r.stderr, name
        if r.returncode != 0:     # a refusal is FILE:LINE: message, exit 2
            assert r.returncode == 2 and all(ln.startswith(f"{path}:") for ln in r.stderr.splitlines()), \
                (name, r.stderr)
    assert hits == [], f"the XML parser made HTTP requests: {hits}"


def test_the_parser_itself_is_hardened_past_the_doctype_refusal(documents):
    docs, hits = documents
    for name, path in docs.items():
        try:
            load_mission(path)
        except MissionFileError as exc:
            assert SECRET not in str(exc), name
        try:
            root = etree.fromstring(path.read_bytes(), _hardened_parser())
        except etree.XMLSyntaxError:
            continue       # e.g. &leak; left undefined: refused, nothing fetched
        assert SECRET.encode() not in etree.tostring(root), name
        try:
            _schema().validate(root.getroottree())
        except etree.XMLSchemaValidateError:
            pass           # an unexpanded entity reference: refused, nothing fetched
    assert hits == [], f"the XML parser made HTTP requests: {hits}"
