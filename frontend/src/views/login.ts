/**
 * Sign-in page, for a server with ANYCOST_API_TOKEN set. The token goes to POST /api/session
 * once; the server answers with an HttpOnly session cookie that every later request carries
 * (fetch, the live stream, file and CSV links). The token itself is kept nowhere in the page.
 * Any 401 brings the user here (`SIGNED_OUT_EVENT`), with the page to go back to in `next`.
 */

import { ApiError, api } from "../api/client";
import { navigate, type RouteContext } from "../router";
import { h, mount } from "../ui/dom";

export function loginView(root: HTMLElement, { query }: RouteContext): void {
  const next = safeNext(query.get("next"));
  const input = h("input", {
    type: "password",
    name: "token",
    autocomplete: "current-password",
    placeholder: "ANYCOST_API_TOKEN",
    required: "",
  }) as HTMLInputElement;
  const error = h("p", { class: "error login-error", role: "alert" });
  const form = h(
    "form",
    { class: "card login" },
    h("h1", null, "Sign in"),
    h(
      "p",
      { class: "muted login-reason" },
      query.get("signed_out")
        ? "Signed out: this server needs its API token."
        : "This server needs its API token (ANYCOST_API_TOKEN).",
    ),
    h("label", null, "token ", input),
    h("button", { type: "submit", name: "sign-in", class: "button primary" }, "Sign in"),
    error,
  );
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    error.textContent = "";
    try {
      await api.signIn(input.value);
      sessionStorage.setItem(WAS_SIGNED_IN, "1"); // a later 401 then reads "signed out"
      window.dispatchEvent(new CustomEvent("anycost:signed-in"));
      navigate(next);
    } catch (e) {
      error.textContent =
        e instanceof ApiError && e.status === 401
          ? "Wrong token."
          : `Could not sign in: ${String(e)}`;
      input.select();
    }
  });
  mount(root, form);
  input.focus();
}

/** Only an in-app path: `next` must not send the user to another site. */
function safeNext(next: string | null): string {
  return next && next.startsWith("/") && !next.startsWith("//") && !next.startsWith("/login")
    ? next
    : "/runs";
}

/** Set in this tab once a sign-in worked: a later 401 is a session that ended, not a first visit. */
export const WAS_SIGNED_IN = "anycost.was-signed-in";
