"""Reaching a Ray cluster: the optional import, the address check, a quiet connection.

``ray`` is imported here only, when the ray engine runs (``signhunter --help`` never imports
it); without it the engine says in one line how to install it. An ``--address`` is tried with
a plain TCP connection first (``ADDRESS_TIMEOUT_S``), so a head that does not answer is one
line naming the address in seconds, not Ray's own minute of retries.
"""

from __future__ import annotations

import logging
import socket
from contextlib import contextmanager

from signhunter.errors import ConfigError

INSTALL = "pip install 'signhunter[ray]' (or pip install 'ray[data]')"
ADDRESS_TIMEOUT_S = 5.0


def require_ray():
    """The ``ray`` module with Ray Data, or a one-line ConfigError saying how to install it."""
    try:
        import ray
        import ray.data  # noqa: F401
    except ImportError:
        raise ConfigError(f"--engine ray needs Ray, which is not installed: {INSTALL}") from None
    return ray


def host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of ``HOST:PORT`` or ``ray://HOST:PORT``; None for ``auto``/``local``."""
    rest = address.split("://", 1)[-1].rstrip("/")
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit() or not host:
        return None
    return host.strip("[]"), int(port)


def check_address(address: str, timeout: float = ADDRESS_TIMEOUT_S) -> None:
    """A one-line ConfigError unless something answers at ``address`` within ``timeout``."""
    hp = host_port(address)
    if hp is None:
        if address in ("auto", "local"):
            return
        raise ConfigError(f"--address {address!r}: expected HOST:PORT, ray://HOST:PORT or auto")
    try:
        with socket.create_connection(hp, timeout=timeout):
            pass
    except OSError as err:
        reason = "no answer" if isinstance(err, TimeoutError) else (err.strerror or str(err))
        raise ConfigError(
            f"no Ray cluster answers at {address} ({reason} within {timeout:g} s): start one "
            "with `ray start --head` or check --address"
        ) from None


@contextmanager
def connected(address: str | None):
    """The ``ray`` module, connected: to the cluster already initialised in this process, to
    ``address``, or (None) to a private cluster on this machine for as long as the body runs
    (shut down after; a cluster found or named is left running)."""
    ray = require_ray()
    quiet = {name: logging.getLogger(name).level for name in ("ray", "ray.data")}
    for name in quiet:
        logging.getLogger(name).setLevel(logging.ERROR)
    started = False
    try:
        if not ray.is_initialized():
            if address is not None:
                check_address(address)
            try:
                ray.init(
                    address=address,
                    include_dashboard=False,
                    log_to_driver=False,
                    configure_logging=False,
                    logging_level=logging.WARNING,
                )
            except (ConnectionError, RuntimeError, ValueError) as err:
                where = address or "a local cluster"
                raise ConfigError(f"cannot connect to Ray at {where}: {_first_line(err)}") from None
            started = True
        ctx = ray.data.DataContext.get_current()
        ctx.enable_progress_bars = False
        ctx.print_on_execution_start = False
        yield ray
    finally:
        if started:
            ray.shutdown()
        for name, level in quiet.items():
            logging.getLogger(name).setLevel(level)


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__
