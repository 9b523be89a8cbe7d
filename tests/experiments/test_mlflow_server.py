"""The smoke experiment against a real `mlflow server` on 127.0.0.1: runs, params and metrics
through the MLflow client, and the trials in the MLflow UI (headless Chromium, Playwright) on
the runs page and on the compare page."""
import json
import os
import shutil
import subprocess
import sys
import time
import urllib.request

import pytest
from mlflow.tracking import MlflowClient

from gw_exp_helpers import SMOKE, clean_env, free_port, gustwind, kill_tree

pytestmark = pytest.mark.slow

CHROMIUM = "/usr/bin/chromium"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    root = tmp_path_factory.mktemp("mlflow_server")
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    log = open(root / "server.log", "w")
    mlflow = os.path.join(os.path.dirname(sys.executable), "mlflow")
    proc = subprocess.Popen(
        [mlflow, "server", "--host", "127.0.0.1", "--port", str(port), "--workers", "1",
         "--backend-store-uri", f"sqlite:///{root}/server.db",
         "--artifacts-destination", str(root / "artifacts")],
        cwd=root, stdout=log, stderr=subprocess.STDOUT, env=clean_env())
    try:
        deadline = time.time() + 180
        while True:
            try:
                with urllib.request.urlopen(f"{uri}/health", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                pass
            assert proc.poll() is None, (root / "server.log").read_text()[-2000:]
            assert time.time() < deadline, "mlflow server did not come up"
            time.sleep(1)
        yield uri, root
    finally:
        kill_tree(proc)
        log.close()


@pytest.fixture(scope="module")
def smoke_on_server(server, tmp_path_factory):
    uri, _ = server
    cwd = tmp_path_factory.mktemp("smoke_client")
    out = gustwind("train", SMOKE, "--local", "--tracking-uri", uri, cwd=cwd)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert not (cwd / "mlflow.db").exists()  # everything went to the server
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name("smoke")
    runs = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    return uri, client, exp, runs


def test_runs_params_metrics_on_the_server(smoke_on_server):
    uri, client, exp, runs = smoke_on_server
    assert sorted(r.data.tags["method"] for r in runs) == ["a3c", "ddpg-D", "sac"]
    for run in runs:
        assert run.info.status == "FINISHED"
        assert run.data.params["spec.wind_level"] == "3"
        assert run.data.params["spec.algorithm"] == run.data.tags["algorithm"]
        steps = [m.step for m in client.get_metric_history(run.info.run_id, "episode/return")]
        assert sorted(steps) == list(range(1, len(steps) + 1)) and len(steps) >= 8
        assert "eval/distance_m_mean" in run.data.metrics
        # artifacts went through the server's artifact proxy
        assert any(a.path == "checkpoints" for a in client.list_artifacts(run.info.run_id))


def test_trials_on_the_runs_page_and_the_compare_page(smoke_on_server):
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} not installed (apt-get install chromium)")
    playwright = pytest.importorskip("playwright.sync_api")
    uri, client, exp, runs = smoke_on_server
    names = [r.info.run_name for r in runs]
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM, headless=True,
            args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                  "--disable-background-networking", "--disable-extensions"])
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            # The experiment's runs list (its default page is the traces view).
            page.goto(f"{uri}/#/experiments/{exp.experiment_id}/runs", timeout=90_000)
            grid = page.locator('[role="row"]', has_text="smoke grid").first
            grid.wait_for(timeout=90_000)
            # Trials are children of the grid's parent run: expand it.
            grid.locator('button[data-component-id*="runnamecellrenderer"]').first.click()
            for name in names:
                page.get_by_text(name, exact=True).first.wait_for(timeout=60_000)
            ids = json.dumps([r.info.run_id for r in runs])
            page.goto(f"{uri}/#/compare-runs?runs={ids}&experiments={json.dumps([exp.experiment_id])}",
                      timeout=90_000)
            page.get_by_text(f"Comparing {len(runs)} Runs", exact=False).first.wait_for(timeout=60_000)
            for name in names:
                page.get_by_text(name, exact=True).first.wait_for(timeout=60_000)
        finally:
            browser.close()
