// Small helpers every module of the page uses: element lookup, number formatting, the banner, the hint.

export const $ = (id) => document.getElementById(id);

export const fmt = (v, d = 2) => (v === null || v === undefined ? "–" : Number(v).toFixed(d));

// Show `text` in the banner below the header ("" hides it); after `ms` milliseconds if given.
export function banner(text, ms) {
  const b = $("banner");
  b.textContent = text; b.hidden = !text;
  if (ms) setTimeout(() => { if (b.textContent === text) b.hidden = true; }, ms);
}

// The hint over the arena saying what a click does now ("" hides it).
export function setHint(text) { $("mode-hint").textContent = text || ""; }

// "come" -> "Come".
export const title = (name) => name.charAt(0).toUpperCase() + name.slice(1);

// `Object.hasOwn`, so that names such as "constructor" never reach a prototype's property.
export const has = (table, key) => typeof key === "string" && Object.prototype.hasOwnProperty.call(table, key);
