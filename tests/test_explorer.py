"""The design explorer in a real browser (issue 23): Playwright drives headless Chromium on
``gyrodesign explore``'s page, started as a user starts it and stopped with Ctrl-C.

Checked: the page loads with no console error and asks nothing of the network beyond
localhost; moving the angular-momentum and stiffness controls changes the plotted loci and
the critical-speed table to what ``gyrodesign modes`` gives for the same vehicle (the
command the page offers, run, compared numerically); an out-of-range value shows the
command line's own error line and leaves the previous view; "save as vehicle TOML"
downloads a file that ``gyrodesign vehicle check`` accepts; an uploaded vehicle file is
explored.  The time from a control change to the redrawn views is measured (printed and
written to the test's folder), never asserted."""

import json
import re
import shutil
import signal
import statistics
import subprocess
import sys
import time

import numpy as np
import pytest

playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(n)), None)
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine "
                                 "(.ci/run installs Debian's where it can)")]
STATUS = "() => Bokeh.documents[0].get_model_by_name('status').text"


@pytest.fixture(scope="module")
def server():
    """``gyrodesign explore --no-browser --port 0``; at the end Ctrl-C, which must stop it
    cleanly (exit 0, within 10 s)."""
    proc = subprocess.Popen([sys.executable, "-m", "gyrodesign", "explore", "--no-browser",
                             "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stdout.readline()
        match = re.search(r"http://127\.0\.0\.1:\d+/", line)
        assert match, line + proc.stderr.read()
        yield match.group(0)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=10) == 0
        assert "explorer stopped" in proc.stdout.read()
    finally:
        if proc.poll() is None:       # whatever failed above, no server is left running
            proc.kill()
            proc.wait()


@pytest.fixture(scope="module")
def browser_page(server):
    """The page, with every console error and every request beyond localhost recorded."""
    errors, outside = [], []

    def route(r):
        if r.request.url.startswith(("http://127.0.0.1", "ws://127.0.0.1")):
            r.continue_()
        else:
            outside.append(r.request.url)
            r.abort()
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1400, "height": 1200})
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.route("**/*", route)
        page.goto(server)
        page.wait_for_function(f"() => window.Bokeh && Bokeh.documents.length > 0 && "
                               f"({STATUS[6:]}).startsWith('view')", timeout=60000)
        yield page, errors, outside
        browser.close()


def _views(page) -> int:
    return int(re.match(r"view (\d+)", page.evaluate(STATUS)).group(1))


def _model(page, name: str, attribute: str):
    return page.evaluate(f"() => Bokeh.documents[0].get_model_by_name('{name}').{attribute}")


def _type(page, control: str, text: str) -> float:
    """Type ``text`` into a control and press Enter; the seconds until the page has redrawn
    or shows the refusal."""
    before, said = _views(page), _model(page, "error", "text")
    start = time.perf_counter()
    box = page.locator(f".gd-{control} input")
    box.fill(text)
    box.press("Enter")
    page.wait_for_function(f"() => parseInt(({STATUS[6:]}).split(' ')[1]) > {before} || "
                           "!['', " + json.dumps(said) + "].includes("
                           "Bokeh.documents[0].get_model_by_name('error').text)", timeout=30000)
    return time.perf_counter() - start


def _modes_json(command: str) -> dict:
    words = command.split()
    assert words[:2] == ["gyrodesign", "modes"]
    done = subprocess.run([sys.executable, "-m", "gyrodesign", *words[1:], "--json"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def _shown_critical(page, wanted: dict[str, str]) -> dict[str, str]:
    """The critical-speed table as the page shows it (waiting up to 5 s for it to show
    ``wanted``: the browser redraws a moment after the data arrive)."""
    for _ in range(50):
        cells = page.locator(".gd-critical_table td").all_inner_texts()
        shown = dict(zip(cells[0::2], cells[1::2]))
        if shown == wanted:
            break
        time.sleep(0.1)
    return shown


def _check_against_the_command(page) -> None:
    """The plotted eigenvalues and the table are what the offered command computes."""
    reference = _modes_json(_model(page, "command", "value"))
    data = _model(page, "modes_data", "data")
    for label, values in reference["modes"].items():
        rows = [k for k, m in enumerate(data["mode"]) if m == label]
        real = np.array([v for v in values["real"] if v is not None])
        imag = np.array([v for v, r in zip(values["imag"], values["real"]) if r is not None])
        assert len(rows) == real.size, label
        np.testing.assert_allclose(np.array(data["real"])[rows], real, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(np.array(data["imag"])[rows], imag, rtol=1e-9, atol=1e-9)
    wanted = {label: ", ".join(f"{u:.4f}" for u in speeds) or "none"
              for label, speeds in reference["critical_speeds"].items()}
    assert _shown_critical(page, wanted) == wanted


def test_page_loads_and_matches_the_command_line(browser_page):
    page, errors, outside = browser_page
    _check_against_the_command(page)
    assert not errors and not outside


def test_moving_momentum_and_stiffness_moves_the_loci_as_modes_computes(browser_page):
    page, errors, _ = browser_page
    before = _model(page, "modes_data", "data")["real"]
    _type(page, "swing_stiffness", "250")
    handle = page.locator(".gd-angular_momentum_slider .noUi-handle")
    handle.focus()
    count = _views(page)
    for _ in range(4):                                # the slider moved by the keyboard
        page.keyboard.press("ArrowRight")
    page.wait_for_function(f"() => parseInt(({STATUS[6:]}).split(' ')[1]) >= {count + 4}",
                           timeout=30000)
    command = _model(page, "command", "value")
    assert "gyroscope.swing_stiffness=250" in command and "angular_momentum=" in command
    assert _model(page, "modes_data", "data")["real"] != before
    _check_against_the_command(page)
    assert not errors


def test_out_of_range_shows_the_cli_error_and_keeps_the_view(browser_page):
    page, errors, _ = browser_page
    view, data = _views(page), _model(page, "modes_data", "data")
    _type(page, "swing_stiffness", "-5")
    cli = subprocess.run([sys.executable, "-m", "gyrodesign", "modes", "--set",
                          "gyroscope.swing_stiffness=-5"], capture_output=True, text=True)
    assert cli.returncode == 2
    assert _model(page, "error", "text") == cli.stderr.strip()
    assert _views(page) == view and _model(page, "modes_data", "data") == data
    assert _model(page, "swing_stiffness", "value") != "-5"     # the value in force again
    _type(page, "swing_stiffness", "260")                        # and it recovers
    assert _model(page, "error", "text") == ""
    assert not errors


def test_saved_toml_is_a_valid_vehicle_with_the_view_s_values(browser_page, tmp_path):
    page, errors, _ = browser_page
    _type(page, "swing_damping", "4.5")
    with page.expect_download() as download:
        page.locator(".gd-save button").click()
    path = tmp_path / download.value.suggested_filename
    download.value.save_as(path)
    check = subprocess.run([sys.executable, "-m", "gyrodesign", "vehicle", "check", str(path),
                            "--json"], capture_output=True, text=True)
    assert check.returncode == 0, check.stderr
    text = path.read_text()
    assert re.search(r"swing_damping = 4\.5\b", text) and re.search(r"swing_stiffness = 260",
                                                                    text)
    assert not errors


def test_an_uploaded_vehicle_is_explored(browser_page, tmp_path):
    page, errors, _ = browser_page
    shown = subprocess.run([sys.executable, "-m", "gyrodesign", "vehicle", "show", "scooter"],
                           capture_output=True, text=True, check=True).stdout
    path = tmp_path / "my_scooter.toml"
    path.write_text(shown)
    count = _views(page)
    page.locator(".gd-upload input").set_input_files(str(path))
    page.wait_for_function(f"() => parseInt(({STATUS[6:]}).split(' ')[1]) > {count}",
                           timeout=60000)
    assert "--vehicle my_scooter.toml" in _model(page, "command", "value")
    assert not errors


def test_a_broken_upload_is_refused_and_keeps_the_view(browser_page, tmp_path):
    page, errors, _ = browser_page
    view, command = _views(page), _model(page, "command", "value")
    path = tmp_path / "broken.toml"
    path.write_bytes(b"[rear_frame]\nmass = -5\n\xff\xfe")
    page.locator(".gd-upload input").set_input_files(str(path))
    page.wait_for_function("() => Bokeh.documents[0].get_model_by_name('error').text"
                           ".startsWith('error: broken.toml')", timeout=30000)
    assert _views(page) == view and _model(page, "command", "value") == command
    assert not errors


def test_time_from_a_change_to_the_redrawn_views(browser_page, tmp_path):
    """Median of 20 changes of the swing stiffness, reference with the passive stabiliser,
    200 speeds (issue 23's benchmark: under 300 ms on 2 cores; reported, not asserted)."""
    page, errors, _ = browser_page
    page.locator(".gd-vehicle select").select_option("reference")
    page.wait_for_function("() => Bokeh.documents[0].get_model_by_name('command').value"
                           ".includes('--vehicle reference')", timeout=60000)
    times = [_type(page, "swing_stiffness", f"{150 + 5 * k}") for k in range(20)]
    median = statistics.median(times)
    (tmp_path / "explorer-timing.json").write_text(json.dumps({"median_s": median,
                                                               "times_s": times}))
    print(f"explorer: change to redrawn views, median of 20: {median * 1e3:.0f} ms")
    assert len(times) == 20 and not errors
