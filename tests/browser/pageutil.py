"""Reading and driving the pendant page: keys by their labels, the LCD by its data-lcd names,
scene nodes through ``window.__viserMutable``."""

from __future__ import annotations

import re
import time

import numpy as np
from playwright.sync_api import Locator, Page, expect

LOAD_TIMEOUT_MS = 60_000


def open_pendant_page(page: Page, url: str, timeout_ms: float = LOAD_TIMEOUT_MS) -> None:
    """Open the page and wait until the scene holds ``/tcp`` and the MCP keys are there."""
    page.goto(url, timeout=timeout_ms)
    page.wait_for_function(
        "() => window.__viserMutable && window.__viserMutable.nodeRefFromName['/tcp']",
        timeout=timeout_ms,
    )
    expect(key(page, "E-STOP")).to_be_visible(timeout=timeout_ms)


def hide_notifications(page: Page) -> None:
    """Mask viser's notices (the "Software WebGL rendering detected" one) before a screenshot."""
    page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")


def key(page: Page, label: str) -> Locator:
    return page.get_by_role("button", name=label, exact=True)


def click(page: Page, label: str) -> None:
    """Click the key (or button) labelled ``label``, once it is enabled."""
    button = key(page, label)
    expect(button).to_be_enabled()
    button.click()


def power_on(page: Page) -> None:
    click(page, "POWER")
    expect(lcd(page, "state")).to_have_text("POWER ON")


def press_key(page: Page, label: str) -> None:
    """Put the mouse down on a key and keep it there (a jog key held)."""
    button = key(page, label)
    expect(button).to_be_enabled()
    box = button.bounding_box()
    assert box is not None
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()


def release_key(page: Page) -> None:
    page.mouse.up()


def text_input(page: Page, label: str) -> Locator:
    """The text box of the viser text input labelled ``label``."""
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]//input"
    )


def lcd(page: Page, name: str) -> Locator:
    return page.locator(f"[data-lcd='{name}']")


def node_pose(page: Page, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Position and quaternion (w, x, y, z) of a scene node relative to viser's world frame."""
    position, xyzw = page.evaluate(
        """(name) => {
            const node = window.__viserMutable.nodeRefFromName[name];
            return [node.position.toArray(), node.quaternion.toArray()];
        }""",
        name,
    )
    x, y, z, w = xyzw
    return np.array(position), np.array([w, x, y, z])


def node_position(page: Page, name: str) -> np.ndarray:
    return node_pose(page, name)[0]


def wait_for_node_pose(
    page: Page, name: str, position, wxyz=None, *, tolerance: float = 1e-9, timeout_s: float = 10.0
) -> None:
    """Wait until node ``name`` is at ``position`` (and ``wxyz``); fail saying where it is."""
    deadline = time.monotonic() + timeout_s
    while True:
        got_position, got_wxyz = node_pose(page, name)
        position_error = float(np.max(np.abs(got_position - position)))
        rotation_error = 0.0 if wxyz is None else 1.0 - abs(float(np.dot(got_wxyz, wxyz)))
        if position_error <= tolerance and rotation_error <= tolerance:
            return
        if time.monotonic() > deadline:
            raise AssertionError(
                f"{name} is at {got_position} {got_wxyz}, expected {position} {wxyz} "
                f"(position error {position_error:.3g} m)"
            )
        page.wait_for_timeout(30)


def wait_until(predicate, timeout_s: float = 10.0, what: str = "the condition") -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def slider_number_input(page: Page, label: str) -> Locator:
    """The number box beside the slider labelled ``label``."""
    uuid = page.locator("label", has_text=label).first.get_attribute("for")
    return page.locator(f"[id='{uuid}']").locator("xpath=..").locator("input[inputmode='decimal']")


def labelled(page: Page, label: str) -> Locator:
    """The input (number box, dropdown) whose label is exactly ``label``."""
    uuid = page.locator("label").filter(has_text=re.compile(f"^{re.escape(label)}$")).first.get_attribute("for")
    return page.locator(f"[id='{uuid}']")


def choose(page: Page, label: str, option: str) -> None:
    """Pick ``option`` in the dropdown labelled ``label``."""
    labelled(page, label).click()
    page.get_by_role("option", name=option, exact=True).click()


def fill_number(page: Page, label: str, value) -> None:
    box = labelled(page, label)
    box.fill(str(value))
    box.press("Tab")


def open_tab(page: Page, title: str) -> None:
    page.locator(f"[role=tab][title='{title}']").click()
