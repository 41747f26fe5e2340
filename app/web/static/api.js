// The public JSON API, and nothing else: every call of the page goes through here.
// With an API key (kept in sessionStorage, i.e. this tab only) every request carries
// `Authorization: Bearer <key>`; without one the requests go out bare.

const KEY_STORAGE = "slimloc.apiKey";

export function apiKey() {
  return sessionStorage.getItem(KEY_STORAGE) || "";
}

export function setApiKey(key) {
  if (key) sessionStorage.setItem(KEY_STORAGE, key);
  else sessionStorage.removeItem(KEY_STORAGE);
}

function headers(extra = {}) {
  const key = apiKey();
  return key ? { ...extra, Authorization: `Bearer ${key}` } : extra;
}

/** An answer of the API that is not 2xx, with its `{"error": {code, message, field}}`. */
export class ApiError extends Error {
  constructor(status, error) {
    super(error.message || `HTTP ${status}`);
    this.status = status;
    this.code = error.code;
    this.field = error.field;
  }
}

async function failure(response) {
  let error = { code: "http_error", message: `HTTP ${response.status}`, field: null };
  try {
    const body = await response.json();
    if (body && body.error) error = body.error;
  } catch (_) {
    // Not JSON (a proxy's page): keep the status line.
  }
  return new ApiError(response.status, error);
}

export async function getJson(path) {
  const response = await fetch(path, { headers: headers() });
  if (!response.ok) throw await failure(response);
  return response.json();
}

export async function postJson(path, body) {
  const response = await fetch(path, {
    method: "POST",
    headers: headers({ "Content-Type": "application/json" }),
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  if (!response.ok) throw await failure(response);
  return response.json();
}

export async function postForm(path, form) {
  const response = await fetch(path, { method: "POST", headers: headers(), body: form });
  if (!response.ok) throw await failure(response);
  return response.json();
}

/** POST a multipart form with upload progress (fetch cannot report it): onProgress(0..1). */
export function postFormWithProgress(path, form, onProgress) {
  return new Promise((resolve, reject) => {
    const request = new XMLHttpRequest();
    request.open("POST", path);
    for (const [name, value] of Object.entries(headers())) request.setRequestHeader(name, value);
    request.upload.onprogress = (event) => {
      if (event.lengthComputable) onProgress(event.loaded / event.total);
    };
    request.onload = () => {
      let body = null;
      try {
        body = JSON.parse(request.responseText);
      } catch (_) {
        body = null;
      }
      if (request.status >= 200 && request.status < 300) resolve(body);
      else reject(new ApiError(request.status, (body && body.error) || { message: `HTTP ${request.status}` }));
    };
    request.onerror = () => reject(new ApiError(0, { message: "the upload did not reach the server" }));
    request.send(form);
  });
}

/** A binary answer (PNG, JPEG, .tar.gz) as an object URL: <img src> cannot send the key. */
export async function getObjectUrl(path) {
  const response = await fetch(path, { headers: headers() });
  if (!response.ok) throw await failure(response);
  return URL.createObjectURL(await response.blob());
}
