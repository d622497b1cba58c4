// The gait explorer's page: wires the panels to the scenario (state.js) and the server
// (api.js). Static files only; every number shown comes from the HTTP API.

import * as api from "./js/api.js";
import { Analysis } from "./js/analysis.js";
import { $, download, setStatus } from "./js/dom.js";
import { Designer } from "./js/designer.js";
import { LimitCycle } from "./js/limitcycle.js";
import { ModelPanel } from "./js/model.js";
import { OptimizePanel } from "./js/optimize.js";
import { Planner } from "./js/plan.js";
import { Simulate } from "./js/simulate.js";
import {
  ScenarioLinkError, Store, decodeHash, defaultScenario, exportScenario, parseScenario, setCompassPresets,
} from "./js/state.js";
import { VizView } from "./js/viz.js";
import { WalkerPanel } from "./js/walker.js";

const TABS = ["design", "simulate", "cycle", "plan", "analysis", "walkers"];
/** Views that show the 3D walk. */
const WITH_VIZ = new Set(["simulate", "plan"]);

function selectTab(store, tab, { focus = false } = {}) {
  if (!TABS.includes(tab)) tab = "design";
  for (const t of TABS) {
    const button = $(`#tab-${t}`), view = $(`#view-${t}`);
    const on = t === tab;
    button.setAttribute("aria-selected", String(on));
    button.tabIndex = on ? 0 : -1;
    view.hidden = !on;
  }
  $("#viz-panel").hidden = !WITH_VIZ.has(tab);
  document.body.dataset.tab = tab;
  if (focus) $(`#tab-${tab}`).focus();
  if (store.s.tab !== tab) store.update((s) => { s.tab = tab; });
}

function wireTabs(store) {
  for (const t of TABS) $(`#tab-${t}`).addEventListener("click", () => selectTab(store, t));
  $(".tabs").addEventListener("keydown", (e) => {
    const i = TABS.indexOf(store.s.tab);
    const next = { ArrowRight: i + 1, ArrowLeft: i - 1, Home: 0, End: TABS.length - 1 }[e.key];
    if (next === undefined) return;
    e.preventDefault();
    selectTab(store, TABS[(next + TABS.length) % TABS.length], { focus: true });
  });
}

function wireScenario(store, panels) {
  const status = $("#app-status");
  $("#scenario-export").addEventListener("click", () => {
    download("gait-explorer-scenario.json", JSON.stringify(exportScenario(store.s), null, 2));
  });
  $("#scenario-import").addEventListener("change", async (e) => {
    const file = e.target.files[0];
    e.target.value = "";
    if (!file) return;
    try {
      applyScenario(store, panels, parseScenario(JSON.parse(await file.text())));
      setStatus(status, `Imported ${file.name}.`, "ok");
    } catch (err) {
      setStatus(status, `Cannot import ${file.name}: ${err.message}`, "error");
    }
  });
  $("#scenario-reset").addEventListener("click", () => applyScenario(store, panels, defaultScenario()));
  window.addEventListener("hashchange", () => {
    const s = readLink(location.hash);
    if (s && JSON.stringify(s) !== JSON.stringify(store.s)) applyScenario(store, panels, s);
  });
}

async function applyScenario(store, panels, scenario) {
  store.replace(scenario);
  panels.model.load(scenario.model);
  await panels.designer.start();
  panels.simulate.load();
  panels.cycle.load();
  panels.plan.load();
  panels.analysis.load();
  await panels.walkers.load();
  await panels.designer.restoreOutputs();
  selectTab(store, scenario.tab);
}

/** The scenario of a link, or null; an unreadable one is said so on the page. */
function readLink(hash) {
  try {
    return decodeHash(hash);
  } catch (err) {
    if (!(err instanceof ScenarioLinkError)) throw err;
    setStatus($("#app-status"), `This link's scenario cannot be read: ${err.message}. `
      + "Showing the default scenario instead.", "error");
    $("#app-status").dataset.reason = "link";
    return null;
  }
}

/** The Walkers tab's pick is the page's walker; a gait found for it walks in Simulate. */
function wireWalkers(store, panels) {
  const walkers = new WalkerPanel($("#walker-panel"), store, panels.model);
  const optimize = new OptimizePanel($("#optimize-panel"), walkers);
  Object.assign(panels, { walkers, optimize });
  walkers.addEventListener("change", (e) => panels.simulate.setWalker(e.detail));
  optimize.addEventListener("simulate", async (e) => {
    const result = e.detail;
    const model = result.request?.model ?? walkers.spec();
    if (JSON.stringify(store.s.walker) !== JSON.stringify(model)) {
      store.update((s) => { s.walker = model; }, { source: "walker" });
      await walkers.load();
    }
    panels.simulate.general.useGait(result.constraint, `found by "find a gait" (${result.walker}, ${result.speed.toFixed(3)} m/s)`);
    selectTab(store, "simulate");
    await panels.simulate.run();
  });
}

async function main() {
  const params = new URLSearchParams(location.search);
  if (params.get("api")) api.setBase(params.get("api"));
  const store = new Store(readLink(location.hash) || defaultScenario());
  const status = $("#app-status");
  window.gaitExplorer = { store };
  try {
    await api.loadOpenApi();
    const version = await api.get("/api/version");
    $("#server-version").textContent = `gaitcore ${version.version}`;
  } catch (err) {
    setStatus(status, `Cannot talk to the gait explorer server: ${err.message}`, "error");
    return;
  }
  wireTabs(store);
  selectTab(store, store.s.tab);
  const viz = new VizView($("#viz-panel"));
  const model = new ModelPanel($("#model-panel"), store);
  const designer = new Designer($("#view-design"), store, model);
  const simulate = new Simulate($("#view-simulate"), store, model, designer, viz);
  const cycle = new LimitCycle($("#view-cycle"), store, model, designer, simulate);
  const plan = new Planner($("#view-plan"), store, model, viz);
  const analysis = new Analysis($("#view-analysis"), store, model);
  const panels = { model, designer, simulate, cycle, plan, analysis };
  window.gaitExplorer.panels = panels;
  simulate.addEventListener("result", (e) => simulate.showsCompass && designer.showOrbit(e.detail));
  analysis.simulate = simulate; // a basin cell walks in Simulate
  await model.init();
  setCompassPresets(model.presets.map((p) => p.name));
  await Promise.all([viz.init(), designer.init()]);
  simulate.init();
  cycle.init();
  plan.init();
  analysis.init();
  wireWalkers(store, panels);
  await panels.walkers.init();
  panels.optimize.init();
  designer.attachWalkers(panels.walkers);
  await designer.restoreOutputs(); // a link's outputs, now that the Walkers tab has its walker
  designer.addEventListener("simulate-outputs", async (e) => {
    try {
      simulate.general.useGait(e.detail, "designed in Design");
    } catch (err) {
      setStatus(status, `Cannot simulate these outputs: ${err.message}`, "error");
      return;
    }
    selectTab(store, "simulate");
    await simulate.run();
  });
  panels.optimize.addEventListener("load", (e) => {
    designer.loadOutputs(e.detail.constraint, panels.walkers.spec());
    selectTab(store, "design");
  });
  plan.useWalkers(panels.walkers); // Plan plans for the walker picked in Walkers
  wireScenario(store, panels);
  store.writeUrl();
  document.body.dataset.ready = "true";
}

main().catch((err) => {
  console.error(err);
  setStatus($("#app-status"), `The page failed to start: ${err.message}`, "error");
});
