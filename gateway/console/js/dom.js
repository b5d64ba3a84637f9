// Small DOM helpers shared by the views: elements built with text content only (never
// innerHTML, so nothing a service returns is parsed as markup), SVG elements, selects.

const SVG_NS = "http://www.w3.org/2000/svg";

/** The element with this data-testid (the e2e tests' contract names every control). */
export function byTestId(id, root = document) {
  const found = root.querySelector(`[data-testid="${id}"]`);
  if (!found) throw new Error(`console markup lacks data-testid=${id}`);
  return found;
}

function fill(node, attrs, children) {
  for (const [name, value] of Object.entries(attrs || {})) {
    if (value === null || value === undefined || value === false) continue;
    if (name === "text") node.textContent = String(value);
    else if (name === "class") node.setAttribute("class", value);
    else if (name.startsWith("on") && typeof value === "function") {
      node.addEventListener(name.slice(2), value);
    } else node.setAttribute(name, value === true ? "" : String(value));
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined || child === false) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

/** An HTML element: el("li", {class: "x", text: "..."}, child, ...). */
export function el(tag, attrs, ...children) {
  return fill(document.createElement(tag), attrs, children);
}

/** An SVG element, attributes as given (numbers are written as they are). */
export function svg(tag, attrs, ...children) {
  return fill(document.createElementNS(SVG_NS, tag), attrs, children);
}

/** Replace a select's options, keeping the current choice when it is still offered. */
export function setOptions(select, items, preferred) {
  const keep = preferred ?? select.value;
  select.replaceChildren(
    ...items.map((item) => {
      const [value, label] = Array.isArray(item) ? item : [item, item];
      return el("option", { value, text: label });
    }),
  );
  const values = items.map((item) => (Array.isArray(item) ? item[0] : item));
  if (values.includes(keep)) select.value = keep;
  return select.value;
}

/** A number with `digits` decimals, or a dash when there is none. */
export function fmt(value, digits = 2) {
  return typeof value === "number" && Number.isFinite(value) ? value.toFixed(digits) : "-";
}

/** A definition list's rows: [[term, description], ...]. */
export function setFacts(dl, rows) {
  dl.replaceChildren(...rows.flatMap(([term, value]) => [el("dt", { text: term }), el("dd", { text: value })]));
}

/** Ask the shell to show another view with `detail` (e.g. {view: "plan", planId}). */
export function openView(view, detail = {}) {
  document.dispatchEvent(new CustomEvent("console:open", { detail: { ...detail, view } }));
}
