"""A local dask cluster says nothing about port 8787 when another cluster holds it.

distributed's scheduler starts its HTTP server on 8787 even without a dashboard and warns in four
lines on the terminal when the port is taken (any other cluster on the machine takes it);
``tagcast segment --engine dask`` asks for a free local port instead."""

from __future__ import annotations

import socket
import warnings

import pytest

pytest.importorskip("distributed")

from tagcast.dask_engine import ClusterOptions, dask_client  # noqa: E402

pytestmark = pytest.mark.slow


def test_no_port_warning_when_8787_is_taken():
    holder = socket.socket()
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        holder.bind(("", 8787))
        holder.listen()
    except OSError:
        pass          # already held by something else: the case under test all the same
    try:
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            with dask_client(ClusterOptions(workers=1)) as client:
                assert client.submit(sum, [1, 2]).result() == 3
        assert not [w for w in seen if "8787" in str(w.message)], [str(w.message) for w in seen]
    finally:
        holder.close()
