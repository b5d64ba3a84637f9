// The error banner: every failed call or stream shows here with the problem's title and
// detail (and the field errors and request id when the platform gave them). Nothing the
// console does is allowed to throw past it.

import { byTestId, el } from "./dom.js";

function describe(error) {
  if (error && typeof error === "object" && "title" in error && "detail" in error) {
    const problem = error.problem || {};
    return {
      title: String(error.title),
      detail: String(error.detail),
      status: error.status ?? problem.status ?? "",
      errors: Array.isArray(problem.errors) ? problem.errors : [],
      requestId: problem.request_id || "",
    };
  }
  const detail = error instanceof Error ? error.message : String(error);
  return { title: "Console error", detail, status: "", errors: [], requestId: "" };
}

export function showError(error) {
  const banner = byTestId("error-banner");
  const { title, detail, status, errors, requestId } = describe(error);
  const parts = [el("strong", { class: "error-title", text: title }), " ",
    el("span", { class: "error-detail", text: detail })];
  if (errors.length) {
    parts.push(el("ul", { class: "error-fields" }, errors.map((e) => el("li", { text: `${e.field}: ${e.message}` }))));
  }
  if (requestId) parts.push(el("small", { class: "muted", text: ` request ${requestId}` }));
  banner.replaceChildren(...parts);
  banner.dataset.status = String(status);
  banner.hidden = false;
}

export function clearError() {
  const banner = byTestId("error-banner");
  banner.hidden = true;
  banner.replaceChildren();
}

/** Wrap an async handler so that whatever it throws lands in the banner. */
export function guard(handler) {
  return async (...args) => {
    try {
      return await handler(...args);
    } catch (error) {
      showError(error);
      return undefined;
    }
  };
}

/** Run `work` marked busy on `button`, so a second click cannot start it twice (whether the
 * button is enabled stays the view's business). */
export function busy(button, work) {
  return guard(async (...args) => {
    if (button.getAttribute("aria-busy") === "true") return;
    button.setAttribute("aria-busy", "true");
    try {
      await work(...args);
    } finally {
      button.removeAttribute("aria-busy");
    }
  });
}
