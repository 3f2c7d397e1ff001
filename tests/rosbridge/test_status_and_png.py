"""rosbridge ``status`` messages (``set_level``: a client hears of its own ops at the level it asked for;
nothing before it asks) and ``png`` compression (the JSON text as a PNG image, fragmented like any text)."""

from __future__ import annotations

import base64
import hashlib
import io
import json

import pytest
from PIL import Image

from mrsched.rosbridge.png import png_bytes


def _png_text(data: str) -> str:
    """What a client does with a ``png`` op's data: the image's RGB pixels as text, padding stripped."""
    img = Image.open(io.BytesIO(base64.b64decode(data)))
    assert img.mode == "RGB"
    return img.tobytes().decode("utf-8").rstrip("\n")


def _status(c, **want):
    return c.expect(lambda m: m.get("op") == "status" and all(m.get(k) == v for k, v in want.items()))


def test_no_status_until_the_client_asks_then_only_its_level_and_above(raw):
    c = raw()
    c.send({"op": "dance", "id": "d0"})
    c.send({"op": "unadvertise", "topic": "/never"})
    c.call("/rosapi/get_time")
    assert [m for m in c.quiet(0.3) if m.get("op") == "status"] == [], "silent by default, as rosbridge_suite"

    c.send({"op": "set_level", "level": "error"})
    c.send({"op": "unadvertise", "topic": "/never"})  # a warning: not heard at "error"
    c.send({"op": "dance", "id": "d1"})
    st = _status(c)
    assert st == {"op": "status", "level": "error", "msg": "unknown op 'dance'", "id": "d1"}
    c.send("{not json")
    assert _status(c)["msg"].startswith("malformed JSON")
    c.send({"op": "call_service", "id": "bad", "service": "/rosapi/get_time", "args": [1]})
    assert _status(c, id="bad")["msg"] == "call_service: args must be an object"

    c.send({"op": "set_level", "level": "warning"})
    c.send({"op": "unadvertise", "id": "u", "topic": "/never"})
    assert _status(c, id="u") == {"op": "status", "level": "warning", "id": "u",
                                  "msg": "unadvertise /never: this client does not advertise it"}
    c.send({"op": "unsubscribe", "topic": "/nobody"})
    assert _status(c)["msg"] == "unsubscribe /nobody: this client is not subscribed to it"
    c.send({"op": "advertise", "topic": "/typed/pt", "type": "geometry_msgs/Point"})
    c.send({"op": "publish", "id": "p", "topic": "/typed/pt", "msg": {"x": 1.0}})
    assert _status(c, id="p") == {"op": "status", "level": "warning", "id": "p",
                                  "msg": "publish on /typed/pt: no y, z; the defaults were used"}
    c.send({"op": "subscribe", "id": "r", "topic": "/untyped/x", "type": "x/Y", "compression": "cbor-raw"})
    assert "come as cbor, not cbor-raw" in _status(c, id="r")["msg"]

    c.send({"op": "set_level", "id": "lv", "level": "loud"})  # refused: the level stays "warning"
    assert _status(c, id="lv")["msg"] == "set_level: level must be one of info, warning, error, none, got 'loud'"
    c.send({"op": "set_level", "level": "info"})
    assert _status(c)["msg"] == "set_level info: done"
    c.send({"op": "subscribe", "id": "s", "topic": "/chatter", "type": "std_msgs/String"})
    assert _status(c, id="s") == {"op": "status", "level": "info", "id": "s", "msg": "subscribe /chatter: done"}

    c.send({"op": "set_level", "level": "none"})
    c.send({"op": "dance"})
    c.call("/rosapi/get_time")
    assert [m for m in c.quiet(0.3) if m.get("op") == "status"] == []


@pytest.mark.parametrize("text", ['{"a":1}', "x" * 10_000, '{"data":"h\\u00e9llo \\u2713"}'])
def test_png_image_holds_the_text_row_by_row(text):
    img = Image.open(io.BytesIO(png_bytes(text)))
    w, h = img.size
    assert img.mode == "RGB" and abs(w - h) <= max(2, 0.2 * w)  # about square
    assert img.tobytes().decode("utf-8").rstrip("\n") == text


def test_png_subscription_and_call_and_with_fragments(server, raw):
    c = raw()
    c.send({"op": "subscribe", "topic": "/big", "compression": "png"})
    c.send({"op": "subscribe", "topic": "/big2", "compression": "png", "fragment_size": 500})
    c.call("/rosapi/get_time")
    body = {"data": "".join(hashlib.sha256(str(i).encode()).hexdigest() for i in range(60))}  # compresses badly
    server.hub.publish("/big", body)
    got = c.expect(lambda m: m.get("op") == "png")
    assert set(got) == {"op", "data"}
    assert json.loads(_png_text(got["data"])) == {"op": "publish", "topic": "/big", "msg": body}

    server.hub.publish("/big2", body)
    first = c.expect(lambda m: m.get("op") == "fragment")
    assert first["total"] > 1
    parts = {first["num"]: first["data"]}
    while len(parts) < first["total"]:
        f = c.expect(lambda m: m.get("op") == "fragment" and m["id"] == first["id"])
        parts[f["num"]] = f["data"]
    whole = json.loads("".join(parts[i] for i in range(first["total"])))
    assert whole["op"] == "png"
    assert json.loads(_png_text(whole["data"]))["msg"] == body

    c.send({"op": "call_service", "id": "t", "service": "/rosapi/get_time", "compression": "png"})
    reply = json.loads(_png_text(c.expect(lambda m: m.get("op") == "png")["data"]))
    assert reply["op"] == "service_response" and reply["id"] == "t" and reply["result"] is True
