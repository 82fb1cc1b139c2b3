"""The sweep's Dask cluster stays off the network (issue 18): every socket a LocalCluster
sweep listens on is a loopback one, its dashboard runs only when asked (then on
127.0.0.1), and a remote scheduler is reached with Dask's TLS, round-tripped here with
self-signed certificates made in the test."""

from __future__ import annotations

import datetime
import ipaddress
import threading
import urllib.request

import psutil
import pytest

import apfc
from apfc.sweep.engine import is_loopback_address, security, sweep
from apfc.sweep.spec import SweepSpec

SPEC = {"name": "sockets", "scenario": "scara", "controllers": ["pid"],
        "set": {"timing.duration": 0.05},
        "axes": [{"name": "m", "path": "payload.mass", "values": [1.0, 2.0, 3.0]}]}


class ListeningSockets:
    """Polls this process and its children (the workers and nannies) for listening inet
    sockets while a sweep runs."""

    def __init__(self, period=0.05):
        self.seen: set[tuple[int, str, int]] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, args=(period,), daemon=True)

    def _poll(self, period):
        me = psutil.Process()
        while not self._stop.is_set():
            for process in [me, *me.children(recursive=True)]:
                try:
                    for c in process.net_connections(kind="inet"):
                        if c.status == psutil.CONN_LISTEN:
                            self.seen.add((process.pid, c.laddr.ip, c.laddr.port))
                except (psutil.NoSuchProcess, psutil.AccessDenied):
                    continue
            self._stop.wait(period)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def _non_loopback(seen):
    return [s for s in seen if not ipaddress.ip_address(s[1]).is_loopback]


SPEC_TOML = """name = "sockets"
scenario = "scara"
controllers = ["pid"]
[set]
"timing.duration" = 0.05
[[axes]]
name = "m"
path = "payload.mass"
values = [1.0, 2.0, 3.0]
"""


def test_apfc_sweep_listens_on_loopback_only_and_has_no_dashboard(tmp_path):
    """`apfc sweep --workers 2`, run by the command line in this process: the scheduler
    listens here, the workers and nannies in child processes; all on loopback."""
    import json

    from apfc.cli import main

    path = tmp_path / "sockets.toml"
    path.write_text(SPEC_TOML)
    me = psutil.Process().pid
    with ListeningSockets() as sockets:
        assert main(["sweep", str(path), "--workers", "2", "--out", str(tmp_path / "out"),
                     "--json", str(tmp_path / "summary.json")]) == 0
    report = json.loads((tmp_path / "summary.json").read_text())
    # 0.05 s of PID is the start-up sag, judged tracking_lost by apfc.simulation.status; it ran
    assert report["runs"] == 3 and sum(report["status"].values()) == 3
    assert "diverged" not in report["status"]
    assert _non_loopback(sockets.seen) == [], sockets.seen
    # The scheduler (here) and the workers (children) were seen listening, on loopback.
    assert any(pid == me for pid, _, _ in sockets.seen), sockets.seen
    assert any(pid != me for pid, _, _ in sockets.seen), sockets.seen
    assert "dashboard" not in report


def test_the_dashboard_on_request_is_on_loopback_and_answers():
    answers = []

    def ask(link):
        with urllib.request.urlopen(link.replace("/status", "/health"), timeout=10) as reply:
            answers.append(reply.status)

    with ListeningSockets() as sockets:
        report: dict = {}
        spec = SweepSpec.from_dict(SPEC)
        # The dashboard is asked while the cluster lives: from a batch's completion.
        import apfc.sweep.engine as engine

        real = engine._progress_bar

        def bar_and_ask(*args, **kwargs):
            ask(report["dashboard"])
            return real(*args, **kwargs)

        engine._progress_bar, restore = bar_and_ask, real
        try:
            sweep(spec, workers=1, progress=False, report=report, dashboard=True)
        finally:
            engine._progress_bar = restore
    assert report["dashboard"].startswith("http://127.0.0.1:")
    assert answers == [200]
    assert _non_loopback(sockets.seen) == [], sockets.seen


def test_without_the_dashboard_the_http_servers_serve_nothing():
    """Dask's scheduler and workers open an HTTP server whatever is asked; without the
    dashboard it answers 404 to the pages the issue found open (/health, /json, /info)."""
    import urllib.error

    from apfc.sweep.engine import local_cluster

    with local_cluster(1) as cluster:
        port = cluster.scheduler.http_server.port
        assert cluster.scheduler.http_server.address == "127.0.0.1"
        for page in ("health", "json/identity.json", "info/main/workers.html"):
            with pytest.raises(urllib.error.HTTPError) as refused:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/{page}", timeout=10)
            assert refused.value.code == 404, page
    with local_cluster(1, dashboard=True) as cluster:
        port = cluster.scheduler.http_server.port
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=10) as reply:
            assert reply.status == 200


@pytest.mark.parametrize("address, loopback", [
    ("tcp://127.0.0.1:8786", True), ("tls://[::1]:8786", True), ("localhost:8786", True),
    ("tcp://10.0.0.5:8786", False), ("tls://scheduler.example:8786", False),
    ("tcp://0.0.0.0:8786", False)])
def test_loopback_addresses(address, loopback):
    assert is_loopback_address(address) is loopback


def test_a_remote_scheduler_without_tls_is_refused_before_any_connection():
    with pytest.raises(ValueError, match="not on this machine: reach it with TLS"):
        sweep(SweepSpec.from_dict(SPEC), "tcp://10.255.255.1:8786", progress=False)


# -- TLS -----------------------------------------------------------------------------------

def _certificates(directory):
    """A self-signed CA, and a node and a client certificate it signs (EC P-256, one day)."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    now = datetime.datetime.now(datetime.timezone.utc)

    def name(common):
        return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common)])

    def write_key(key, path):
        path.write_bytes(key.private_bytes(serialization.Encoding.PEM,
                                           serialization.PrivateFormat.PKCS8,
                                           serialization.NoEncryption()))

    def build(subject, issuer, key, signer, ca):
        builder = (x509.CertificateBuilder().subject_name(subject).issuer_name(issuer)
                   .public_key(key.public_key()).serial_number(x509.random_serial_number())
                   .not_valid_before(now - datetime.timedelta(hours=1))
                   .not_valid_after(now + datetime.timedelta(days=1))
                   .add_extension(x509.BasicConstraints(ca=ca, path_length=None), critical=True))
        if ca:
            builder = builder.add_extension(x509.KeyUsage(
                digital_signature=True, key_cert_sign=True, crl_sign=True,
                content_commitment=False, key_encipherment=False, data_encipherment=False,
                key_agreement=False, encipher_only=False, decipher_only=False), critical=True)
        else:
            builder = builder.add_extension(x509.SubjectAlternativeName(
                [x509.DNSName("localhost"),
                 x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]), critical=False)
        return builder.sign(signer, hashes.SHA256())

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = build(name("apfc test CA"), name("apfc test CA"), ca_key, ca_key, ca=True)
    paths = {"ca": directory / "ca.pem"}
    paths["ca"].write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    for who in ("node", "client"):
        key = ec.generate_private_key(ec.SECP256R1())
        cert = build(name(f"apfc test {who}"), ca.subject, key, ca_key, ca=False)
        paths[f"{who}_cert"] = directory / f"{who}.pem"
        paths[f"{who}_key"] = directory / f"{who}-key.pem"
        paths[f"{who}_cert"].write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        write_key(key, paths[f"{who}_key"])
    return paths


@pytest.fixture(scope="module")
def tls_cluster(tmp_path_factory):
    """A TLS-only Dask cluster on loopback (one in-process worker) and its certificates."""
    pytest.importorskip("cryptography")
    from distributed import LocalCluster
    from distributed.security import Security

    paths = _certificates(tmp_path_factory.mktemp("tls"))
    node = Security(tls_ca_file=str(paths["ca"]), require_encryption=True,
                    tls_scheduler_cert=str(paths["node_cert"]),
                    tls_scheduler_key=str(paths["node_key"]),
                    tls_worker_cert=str(paths["node_cert"]), tls_worker_key=str(paths["node_key"]),
                    tls_client_cert=str(paths["node_cert"]), tls_client_key=str(paths["node_key"]))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls://",
                      host="127.0.0.1", security=node, dashboard_address=None) as cluster:
        yield cluster.scheduler_address, paths


def test_a_sweep_round_trips_over_tls(tls_cluster):
    address, paths = tls_cluster
    assert address.startswith("tls://127.0.0.1:")
    spec = SweepSpec.from_dict(SPEC)
    tls = security(str(paths["ca"]), str(paths["client_cert"]), str(paths["client_key"]))
    frame = sweep(spec, address, progress=False, security=tls)
    # 0.05 s of PID: its start-up sag is tracking_lost by apfc.simulation.status; it ran
    assert frame["status"].isin(["ok", "tracking_lost"]).all() and len(frame) == 3
    # The rows are the runs' own: each E_A as a direct run of its point gives it.
    for _, row in frame.iterrows():
        point = {"m": row["m"]}
        expected = apfc.simulate(spec.scenario(point), "pid").metrics["E_A"]
        assert row["E_A"] == pytest.approx(expected, rel=1e-12)


def test_the_same_tls_settings_from_a_dask_config_file(tls_cluster, tmp_path):
    address, paths = tls_cluster
    config = tmp_path / "dask.yaml"
    config.write_text(
        "distributed:\n  comm:\n    require-encryption: true\n    tls:\n"
        f"      ca-file: {paths['ca']}\n      client:\n"
        f"        cert: {paths['client_cert']}\n        key: {paths['client_key']}\n")
    tls = security(dask_config=str(config))
    assert tls.tls_ca_file == str(paths["ca"]) and tls.require_encryption
    import dask

    assert dask.config.get("distributed.comm.tls.ca-file", None) != str(paths["ca"])
    frame = sweep(SweepSpec.from_dict(SPEC), address, progress=False, security=tls)
    assert frame["status"].isin(["ok", "tracking_lost"]).all()


def test_a_tls_scheduler_without_certificates_is_a_clear_error(tls_cluster):
    address, _ = tls_cluster
    with pytest.raises(ValueError, match="speaks TLS"):
        sweep(SweepSpec.from_dict(SPEC), address, progress=False)


def test_tls_options_must_come_together(tmp_path):
    ca = tmp_path / "ca.pem"
    ca.write_text("x")
    with pytest.raises(ValueError, match="missing --tls-cert, --tls-key"):
        security(str(ca))
    with pytest.raises(ValueError, match="--tls-key '.*nope.pem' does not exist"):
        security(str(ca), str(ca), str(tmp_path / "nope.pem"))
