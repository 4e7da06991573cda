/** The runs selected for Compare, kept for the session so the nav's Compare link finds them. */

const KEY = "anycost.selection";

export function getSelection(): number[] {
  try {
    return (JSON.parse(sessionStorage.getItem(KEY) ?? "[]") as unknown[])
      .map(Number)
      .filter(Number.isInteger);
  } catch {
    return [];
  }
}

export function setSelection(ids: readonly number[]): void {
  sessionStorage.setItem(KEY, JSON.stringify(ids));
  window.dispatchEvent(new CustomEvent("anycost:selection"));
}
