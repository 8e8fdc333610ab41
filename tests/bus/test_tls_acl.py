"""The multi-machine set-up of docs/safety.md, on loopback: a router and client nodes over
zenoh's TLS with mutual authentication, and its access control, loaded from the shipped
``docs/zenoh/router.json5`` and ``docs/zenoh/node.json5`` as they are, with certificates made
at test time by a self-made CA (the ``openssl`` command)."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bus.errors import ConfigError, IntersegError
from bus.keys import Node, key
from bus.messages import (
    Ack,
    ArmRequest,
    ArmState,
    CaptureRequest,
    CartesianMove,
    MoveOutcome,
    RgbdFrame,
)
from bus.node import NodeHandle, wait_for
from bus.rpc import call
from bus.session import BusConfig, free_loopback_endpoint, open_session, zenoh_config
from hw.fakes import FakeArm, FakeForceTorque, FakeHead
from hw.node import DriverNode

DOCS = Path(__file__).resolve().parents[2] / "docs" / "zenoh"
ROUTER, NODE = DOCS / "router.json5", DOCS / "node.json5"

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def make_ca(folder: Path, name: str) -> None:
    """A self-signed CA: ``<name>.pem`` and ``<name>-key.pem`` in ``folder``."""
    _openssl(
        "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
        "-keyout", f"{name}-key.pem", "-out", f"{name}.pem", "-days", "2", "-subj", f"/CN={name}",
        "-addext", "basicConstraints=critical,CA:TRUE",
        "-addext", "keyUsage=critical,keyCertSign,cRLSign",
        cwd=folder,
    )  # fmt: skip


def make_cert(folder: Path, ca: str, name: str) -> None:
    """``<name>.pem`` / ``<name>-key.pem`` signed by ``ca``: common name ``name``, for
    127.0.0.1 and localhost, usable by a server and a client."""
    (folder / f"{name}.ext").write_text(
        "subjectAltName=IP:127.0.0.1,DNS:localhost\n"
        "basicConstraints=critical,CA:FALSE\n"
        "keyUsage=critical,digitalSignature\n"
        "extendedKeyUsage=serverAuth,clientAuth\n"
    )
    _openssl(
        "req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
        "-keyout", f"{name}-key.pem", "-out", f"{name}.csr", "-subj", f"/CN={name}",
        cwd=folder,
    )  # fmt: skip
    _openssl(
        "x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}-key.pem",
        "-CAcreateserial", "-out", f"{name}.pem", "-days", "2", "-extfile", f"{name}.ext",
        cwd=folder,
    )  # fmt: skip


class Network:
    """The router of ``router.json5`` on a free loopback TLS port, and client nodes of
    ``node.json5``, each with its own certificate (run from ``folder``, whose ``certs/``
    holds them, as the files' relative paths expect)."""

    def __init__(self, folder: Path) -> None:
        self.certs = folder / "certs"
        self.endpoint = "tls/" + free_loopback_endpoint().split("/", 1)[1]
        self.sessions: list[Any] = []
        self.router = self._open(BusConfig(config_file=str(ROUTER), listen=(self.endpoint,)))

    def _open(self, cfg: BusConfig) -> Any:
        s = open_session(cfg)
        self.sessions.append(s)
        return s

    def node(self, name: str, ca: str = "ca") -> Any:
        """A client node with ``certs/<name>.pem`` (trusting ``certs/<ca>.pem``)."""
        tls = "transport/link/tls/"
        return self._open(
            BusConfig(
                config_file=str(NODE),
                connect=(self.endpoint,),
                extra={
                    f"{tls}connect_certificate": f'"certs/{name}.pem"',
                    f"{tls}connect_private_key": f'"certs/{name}-key.pem"',
                    f"{tls}root_ca_certificate": f'"certs/{ca}.pem"',
                },
            )
        )

    def close(self) -> None:
        for s in reversed(self.sessions):
            s.close()


@pytest.fixture
def network(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Network]:
    certs = tmp_path / "certs"
    certs.mkdir()
    make_ca(certs, "ca")
    make_ca(certs, "rogue")  # a CA the network does not trust
    for name in ("router", "driver", "tree", "manipulation", "perception"):
        make_cert(certs, "ca", name)
    make_cert(certs, "rogue", "intruder")
    monkeypatch.chdir(tmp_path)
    net = Network(tmp_path)
    yield net
    net.close()


def test_the_shipped_files_keep_their_modes() -> None:
    """A config file's mode is kept (a ``client`` made a peer would open plain links to the
    other peers, around the router's TLS and rules); without a file, a peer."""
    assert zenoh_config(BusConfig(config_file=str(NODE)), [], []).get_json("mode") == '"client"'
    assert zenoh_config(BusConfig(config_file=str(ROUTER)), [], []).get_json("mode") == '"router"'
    assert zenoh_config(BusConfig(), [], []).get_json("mode") == '"peer"'
    forced = BusConfig(config_file=str(NODE), mode="peer")
    assert zenoh_config(forced, [], []).get_json("mode") == '"peer"'
    with pytest.raises(ConfigError, match="bus mode"):
        zenoh_config(BusConfig(mode="bridge"), [], [])


@pytest.mark.slow
def test_rpc_over_tls_and_the_arm_keys_only_for_the_nodes_allowed(network: Network) -> None:
    arm = FakeArm(ft=FakeForceTorque(), time_scale=50.0)
    with DriverNode(network.node("driver"), FakeHead(), [arm], arm.ft):
        tree, manipulation = network.node("tree"), network.node("manipulation")
        perception = network.node("perception")
        for s in (tree, manipulation, perception):
            wait_for(s, [Node.HEAD, Node.ARM, Node.FT], timeout_s=10.0)
        # the project's RPC works over the TLS links
        frame = call(perception, key(Node.HEAD, "capture"), CaptureRequest(), RgbdFrame, 5.0)
        assert frame.rgb.shape[2] == 3
        state = call(manipulation, key(Node.ARM, "state"), ArmRequest(), ArmState, 5.0)
        assert state.arm_id == "arm0"
        # the perception node may not command the arm: its move and stop never reach it
        move = CartesianMove(np.array([[0.5, 0.1, 0.4]]), speed_mps=0.5)
        with pytest.raises(IntersegError):
            call(perception, key(Node.ARM, "move"), move, MoveOutcome, 3.0)
        with pytest.raises(IntersegError):
            call(perception, key(Node.ARM, "stop"), ArmRequest("*"), Ack, 3.0)
        assert arm.moves == []
        # ...nor through the manipulation node: its push request never reaches it
        pushes: list[object] = []
        with NodeHandle(manipulation, Node.MANIPULATION) as man:
            man.serve("push", lambda r: pushes.append(r) or Ack(True, "pushed"), ArmRequest)
            assert call(tree, key(Node.MANIPULATION, "push"), ArmRequest(), Ack, 5.0).ok
            with pytest.raises(IntersegError):
                call(perception, key(Node.MANIPULATION, "push"), ArmRequest(), Ack, 3.0)
        assert len(pushes) == 1  # the tree's
        # ...nor pose as the arm: a stop the tree sends is answered by the driver alone
        impostor: list[ArmRequest] = []
        with NodeHandle(perception, Node.ARM) as fake_arm:
            fake_arm.serve("stop", lambda r: impostor.append(r) or Ack(True, "fake"), ArmRequest)
            ack = call(tree, key(Node.ARM, "stop"), ArmRequest("*"), Ack, 5.0)
        assert ack.message == "stopped" and not impostor
        # the tree and manipulation may
        call(tree, key(Node.ARM, "resume"), ArmRequest("*"), Ack, 5.0)
        out = call(manipulation, key(Node.ARM, "move"), move, MoveOutcome, 10.0)
        assert out.status.value == "reached" and len(arm.moves) == 1


@pytest.mark.slow
@pytest.mark.parametrize(
    ("cert", "trusts"),
    [
        ("intruder", "ca"),  # a certificate the network's CA did not sign
        ("tree", "rogue"),  # a node that does not trust the router's certificate
    ],
)
def test_a_node_outside_the_ca_cannot_connect(network: Network, cert: str, trusts: str) -> None:
    with pytest.raises(ConfigError, match="cannot open a zenoh session"):
        network.node(cert, ca=trusts)


@pytest.mark.slow
def test_a_plain_tcp_client_cannot_connect(network: Network) -> None:
    port = network.endpoint.rsplit(":", 1)[1]
    with pytest.raises(ConfigError, match="cannot open a zenoh session"):
        open_session(BusConfig(connect=(f"tcp/127.0.0.1:{port}",), mode="client"))
