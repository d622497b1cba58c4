"""The Walkers tab: it opens on the page's walker (the side panel's compass preset), pick
RABBIT, see it drawn to scale with its parameters, find a gait for a target speed with
progress shown, and read the result; a hostile URDF is refused with the server's reason
(and the page keeps its walker)."""


from tests.ui_helpers import open_page, phone_shot, shot, wait_for
from tests.viz_helpers import hue_counts

VIZ = False  # the walker's drawing is the page's own canvas


def test_pick_rabbit_and_find_a_gait(browser, server, tmp_path):
    page, rec = open_page(browser, server, settle=False)
    try:
        page.click("#tab-walkers")
        # The page's walker: the side panel's compass preset until another is picked.
        page.wait_for_selector("#walker-canvas[data-walker=goswami]")
        page.select_option("#walker-pick", "three_link")
        page.wait_for_selector("#walker-canvas[data-walker=three_link]")
        page.select_option("#walker-pick", "rabbit")
        page.wait_for_selector("#walker-canvas[data-walker=rabbit]")
        # Five links drawn in mid-stride, the stance side blue and the swing side orange
        # (the 3D view's colours): the drawing is there and not one blot.
        assert page.get_attribute("#walker-canvas", "data-segments") == "5"
        hues = hue_counts(page.locator("#walker-canvas").screenshot(), (0, 0, 2000, 2000))
        assert hues["stance"] > 100 and hues["swing"] > 100, hues
        assert "32.000 kg" in page.text_content("#walker-summary")
        torso = page.locator("input[data-path='links[2].mass']")
        assert torso.input_value() == "12"
        row = page.locator("#walker-params tr", has=torso)
        assert "kg" in row.text_content() and "[0, 1.0000e+5]" in row.text_content()
        shot(page, "walkers_rabbit_1280.png")

        page.fill("#opt-speed", "0.75")
        page.fill("#opt-torque", "150")
        page.click("#opt-run")
        page.wait_for_selector("#opt-job[data-status=running]", timeout=60_000)
        wait_for(lambda: "iterations" in page.text_content("#opt-job"), timeout=120,
                 what="progress in iterations")
        page.locator("#opt-job").scroll_into_view_if_needed()
        shot(page, "walkers_optimising_1280.png")
        page.wait_for_selector("#optimize-panel[data-state=optimal]", timeout=280_000)
        body = rec.posted("/api/gaits/optimize")[-1]
        assert body["model"] == "rabbit" and body["speed"] == 0.75
        assert body["limits"]["torque_limit"] == 150
        result = page.text_content("#opt-result")
        assert "N²·m·s" in result and "m/s" in result
        speed = page.text_content("#opt-result dd[data-key=speed]")
        assert speed.startswith("0.750"), speed
        assert page.text_content("#opt-result dd[data-key=binding]")
        page.locator("#opt-result").scroll_into_view_if_needed()
        shot(page, "walkers_gait_found_1280.png")

        hostile = tmp_path / "laughs.urdf"
        hostile.write_text('<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "ha">]>'
                           '<robot name="&a;"/>')
        page.set_input_files("#walker-urdf", str(hostile))
        page.wait_for_selector("#walker-status[data-kind=error]")
        assert "DOCTYPE" in page.text_content("#walker-status")
        assert page.get_attribute("#walker-canvas", "data-walker") == "rabbit"
        # The only console line: the browser's note of the refused upload's 422.
        assert [e for e in rec.errors if "status of 422" not in e] == [], rec.errors
        phone_shot(page, "walkers_phone.png")  # nothing sticks out sideways
    finally:
        page.close()
