"""Shared helpers of Glint's outside clients in Python (eclipse-zenoh + cbor2): a
loopback-only client session, message headers, and a queryable loop that answers
every request with a reply or an ErrorReply naming the problem (docs/wire.md)."""
import argparse
import json
import signal
import sys
import time

import cbor2
import zenoh

SCHEMA = 1


def header(seq, frame_id="world"):
    return {"seq": seq, "stamp_ns": time.time_ns(), "frame_id": frame_id}


def error_reply(kind, message):
    return {"schema": SCHEMA, "header": header(0, ""), "kind": kind, "message": message}


class BadInput(Exception):
    """A request that cannot be served: answered as an ErrorReply of kind bad_input."""


def open_session(router, user=None, password=None):
    if not (router.startswith("tcp/127.") or router.startswith("tcp/localhost")):
        sys.exit(f"{router}: these drivers connect to loopback routers only")
    conf = {
        "mode": "client",
        "connect": {"endpoints": [router]},
        "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    if user is not None:
        conf["transport"] = {"auth": {"usrpwd": {"user": user, "password": password}}}
    return zenoh.open(zenoh.Config.from_json5(json.dumps(conf)))


def serve(session, key, handler, log):
    """Declares a queryable on `key`: handler(request dict) -> reply dict."""

    def on_query(query):
        try:
            payload = query.payload
            if payload is None:
                raise BadInput(f"empty request to {key}")
            try:
                req = cbor2.loads(payload.to_bytes())
            except Exception as e:  # noqa: BLE001 - any decoding failure is bad input
                raise BadInput(f"request to {key} is not CBOR: {e}") from e
            if not isinstance(req, dict):
                raise BadInput(f"request to {key} is not a CBOR map")
            if req.get("schema") != SCHEMA:
                query.reply_err(cbor2.dumps(error_reply("schema_version", f"schema {req.get('schema')!r}, this driver speaks {SCHEMA}")))
                return
            query.reply(key, cbor2.dumps(handler(req)))
        except BadInput as e:
            log(f"refused: {e}")
            query.reply_err(cbor2.dumps(error_reply("bad_input", str(e))))
        except Exception as e:  # noqa: BLE001 - a driver never dies on one request
            log(f"failed: {e!r}")
            query.reply_err(cbor2.dumps(error_reply("internal", f"{key}: {e!r}")))

    return session.declare_queryable(key, on_query)


def _stop(*_):
    raise KeyboardInterrupt


def driver_args(extra=None):
    """The command line every driver shares (router, cell, identity), plus `extra(ap)`;
    SIGTERM then stops the driver like Ctrl-C (a script's background job ignores SIGINT)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--router", default="tcp/127.0.0.1:7447")
    ap.add_argument("--cell", default="cell0")
    ap.add_argument("--user", help="identity, when the router has access control on")
    ap.add_argument("--password")
    if extra:
        extra(ap)
    a = ap.parse_args()
    signal.signal(signal.SIGTERM, _stop)
    return a


def run_until_stopped(session, alive_key, declared, log, what):
    """Declares the node's liveliness token, then serves until Ctrl-C or SIGTERM, and
    undeclares the token and everything in `declared` (queryables, subscribers)."""
    token = session.liveliness().declare_token(alive_key)
    log(what)
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        pass
    token.undeclare()
    for d in declared:
        d.undeclare()
