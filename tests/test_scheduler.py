"""Issue 18: ``--scheduler`` pointed at something that is not a Dask scheduler is refused in seconds
(it hung until the other server closed, or read its bytes as frames of exabytes)."""

from __future__ import annotations

import contextlib
import socket
import threading
import time

import pytest

from aeroharvest.sweeps.executors import dask_client
from aeroharvest.validation import ParameterError

pytest.importorskip("distributed")


@contextlib.contextmanager
def serve(greeting: bytes | None):
    """Inside, a TCP server on a free local port that sends ``greeting`` (None: nothing) to each
    client and keeps the connection open (yields its address); at the end every socket is closed."""
    server = socket.create_server(("127.0.0.1", 0))
    held: list[socket.socket] = []

    done = threading.Event()
    server.settimeout(0.05)

    def accept():
        while not done.is_set():
            try:
                connection, _ = server.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            held.append(connection)
            if greeting is not None:
                connection.sendall(greeting)

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        done.set()
        thread.join(5.0)
        server.close()
        for connection in held:
            connection.close()


@pytest.mark.parametrize(
    ("greeting", "reason"),
    [
        (None, "sent nothing in 1 s: it is not a Dask scheduler"),  # HTTP waits for a request
        (b"SSH-2.0-OpenSSH_9.6\r\n" * 4, "does not speak Dask's protocol"),
        ((2**62).to_bytes(8, "little") * 4, "does not speak Dask's protocol"),  # exabyte frames
    ],
)
def test_a_server_that_is_not_a_dask_scheduler_is_refused_in_seconds(greeting, reason):
    with serve(greeting) as address:
        start = time.monotonic()
        with pytest.raises(ParameterError, match="cannot connect") as refused:
            dask_client(address, timeout=1.0)
        assert time.monotonic() - start < 5.0
    assert reason in str(refused.value) and refused.value.field == "scheduler"


def test_nothing_listening_and_malformed_addresses_are_refused_at_once():
    probe = socket.create_server(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # nothing listens there now
    cases = {
        f"tcp://127.0.0.1:{port}": "Connection refused",
        "nonsense": "missing port",
        "tcp://127.0.0.1:70000": "port 70000 is not 1 to 65535",
        "ws://127.0.0.1:8786": "the protocol 'ws' is not tcp",
    }
    for address, reason in cases.items():
        start = time.monotonic()
        with pytest.raises(ParameterError, match="cannot connect") as refused:
            dask_client(address, timeout=1.0)
        assert reason in str(refused.value), (address, str(refused.value))
        assert time.monotonic() - start < 3.0
