// The console's shell: the key form, the tabs (location.hash picks the view), the error
// banner, and the hand-over between views (`console:open` events: the talk view opens a plan
// in the plan view, the persona view its driven robot in the simulator view).

import { getKey, onKeyState, setKey } from "./api.js";
import { clearError, guard, showError } from "./banner.js";
import { byTestId } from "./dom.js";
import * as health from "./health.js";
import * as motion from "./motion.js";
import * as persona from "./persona.js";
import * as plan from "./plan.js";
import * as sim from "./sim.js";
import * as talk from "./talk.js";

const VIEWS = { sim, talk, plan, persona, motion, health };
const OPEN_VIEWS = new Set(["health"]); // /readyz and /metrics need no key; the others wait for one
const DEFAULT_VIEW = "sim";
const started = new Map(); // view name -> the promise of its init
let current = null;

const KEY_TEXT = {
  unset: "no key",
  set: "key set (this tab only)",
  accepted: "key accepted",
  refused: "key refused (401)",
};

function viewFromHash() {
  const name = location.hash.replace(/^#/, "");
  return name in VIEWS ? name : DEFAULT_VIEW;
}

function start(name) {
  if (!started.has(name)) started.set(name, guard(VIEWS[name].init)());
  return started.get(name);
}

async function select(name) {
  if (current && current !== name) VIEWS[current].hide?.();
  current = name;
  for (const view of Object.keys(VIEWS)) {
    byTestId(`view-${view}`).hidden = view !== name;
    const tab = byTestId(`tab-${view}`);
    tab.classList.toggle("active", view === name);
    if (view === name) tab.setAttribute("aria-current", "page");
    else tab.removeAttribute("aria-current");
  }
  if (!getKey() && !OPEN_VIEWS.has(name)) return; // started once a key is given
  await start(name);
  if (current === name) VIEWS[name].show?.();
}

/** Another view asked for `detail.view` to show something (`detail` is passed on). */
async function openIn(detail) {
  const name = detail?.view;
  if (!(name in VIEWS)) return;
  if (location.hash !== `#${name}`) history.pushState(null, "", `#${name}`);
  await select(name);
  await VIEWS[name].open?.(detail);
}

function wireKey() {
  const form = document.getElementById("key-form");
  const input = byTestId("key-input");
  const status = byTestId("key-status");
  onKeyState((state) => {
    status.textContent = KEY_TEXT[state] || state;
    status.dataset.state = state;
  });
  form.addEventListener("submit", guard(async (event) => {
    event.preventDefault();
    setKey(input.value.trim());
    input.value = "";
    clearError();
    // Views started before fetch again with the key; the one shown starts if it waited.
    for (const [name, promise] of started) {
      await promise;
      await VIEWS[name].onKey?.();
    }
    if (current && !started.has(current)) await select(current);
  }));
  if (!getKey()) input.focus();
}

function boot() {
  // The last net: nothing may reach the browser's console uncaught.
  window.addEventListener("unhandledrejection", (event) => {
    event.preventDefault();
    showError(event.reason);
  });
  window.addEventListener("error", (event) => {
    event.preventDefault();
    showError(event.error || event.message);
  });
  const banner = byTestId("error-banner");
  banner.addEventListener("click", clearError);
  wireKey();
  window.addEventListener("hashchange", guard(() => select(viewFromHash())));
  document.addEventListener("console:open", guard((event) => openIn(event.detail)));
  window.addEventListener("pagehide", () => {
    for (const view of Object.values(VIEWS)) view.leave?.();
  });
  guard(() => select(viewFromHash()))();
}

boot();
