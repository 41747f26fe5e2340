// The slimloc page: datasets, reductions, database versions, localization and evaluations,
// each a section shown by the URL's hash (#datasets, ...). Data comes from the API only.
import {
  ApiError, apiKey, getJson, getObjectUrl, postForm, postFormWithProgress, postJson, setApiKey,
} from "./api.js";

const POLL_MS = 1000;
const MAX_MATCH_LINES = 60;
const FINAL = new Set(["succeeded", "failed", "cancelled"]);
const $ = (selector, root = document) => root.querySelector(selector);

/** A DOM element: el("td", {class: "x"}, "text", child, ...). */
function el(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [name, value] of Object.entries(attributes)) {
    if (value === false || value === null || value === undefined) continue;
    if (name.startsWith("on")) node.addEventListener(name.slice(2), value);
    else node.setAttribute(name, value === true ? "" : value);
  }
  for (const child of children.flat()) {
    if (child !== null && child !== undefined) node.append(child);
  }
  return node;
}

function notice(message) {
  $("#notice").textContent = message;
}

function formatBytes(bytes) {
  if (bytes === null || bytes === undefined) return "–";
  const units = ["B", "KiB", "MiB", "GiB"];
  let value = bytes;
  let unit = 0;
  while (value >= 1024 && unit < units.length - 1) {
    value /= 1024;
    unit += 1;
  }
  return `${value.toFixed(unit ? 1 : 0)} ${units[unit]}`;
}

const dash = (value) => (value === null || value === undefined ? "–" : String(value));

function progressCell(job) {
  const value = Number(job.progress || 0);
  return el("td", {},
    el("progress", { max: "1", value: String(value), "aria-label": `progress of ${job.stage || job.status}` }),
    el("span", { class: "stage" }, ` ${Math.round(value * 100)}% ${job.stage || ""}`));
}

// ------------------------------------------------------------------ field errors

/** Show the API's validation message next to each field it names ("params.threshold: ..."). */
function showErrors(form, error, statusNode) {
  clearErrors(form);
  // "a: msg; b: msg": one entry per field; a "; " inside a message continues that message.
  const entries = [];
  for (const part of String(error.message).split("; ")) {
    const match = part.match(/^([A-Za-z0-9_.]+): (.*)$/);
    if (match) entries.push([match[1], match[2]]);
    else if (entries.length) entries[entries.length - 1][1] += `; ${part}`;
    else entries.push([error.field, part]);
  }
  let placed = false;
  for (const [field, text] of entries) {
    const holder = field && form.querySelector(`[data-field="${CSS.escape(field)}"] .error`);
    if (holder) {
      holder.textContent = text;
      const input = holder.parentElement.querySelector("input, select");
      if (input) input.setAttribute("aria-invalid", "true");
      placed = true;
    }
  }
  if (statusNode) statusNode.textContent = placed ? "Please correct the marked fields." : error.message;
}

function clearErrors(form) {
  for (const node of form.querySelectorAll(".error")) node.textContent = "";
  for (const node of form.querySelectorAll("[aria-invalid]")) node.removeAttribute("aria-invalid");
}

// ------------------------------------------------------------------ datasets

const state = { datasets: [], reductions: [], evaluations: [], databases: [], versions: {} };

async function refreshDatasets() {
  const page = await getJson("/datasets?limit=100");
  state.datasets = page.items;
  const body = $("#dataset-table tbody");
  body.replaceChildren(...page.items.map((d) => el("tr", { "data-id": d.id },
    el("td", {}, d.name),
    el("td", { class: `status ${d.status}` }, d.status),
    progressCell(d),
    el("td", {}, String(d.images)),
    el("td", {}, d.places.map((p) => `${p.name} (${p.images})`).join(", ")),
    el("td", {}, dash(d.points)),
    el("td", {}, d.errors.map((e) => e.message).join("; ") || "–"),
  )));
  const select = $("#reduction-dataset");
  const chosen = select.value;
  const ready = page.items.filter((d) => d.status === "succeeded");
  select.replaceChildren(...(ready.length ? ready.map((d) => el("option", { value: d.id },
    `${d.name} (${d.images} photos, ${d.id.slice(0, 8)})`)) : [el("option", { value: "" }, "no indexed dataset yet")]));
  if (ready.some((d) => d.id === chosen)) select.value = chosen;
  return page.items.some((d) => !FINAL.has(d.status));
}

$("#upload-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const form = event.currentTarget;
  clearErrors(form);
  const file = $("#upload-archive").files[0];
  const status = $("#upload-status");
  if (!file) {
    $("[data-field=archive] .error", form).textContent = "choose a zip or tar archive";
    return;
  }
  const data = new FormData();
  data.append("archive", file, file.name);
  data.append("name", $("#upload-name").value || file.name.replace(/\.(zip|tar.*|tgz)$/i, ""));
  for (const name of ["vocab_size", "max_features", "max_size"]) {
    const value = form.elements[name].value;
    if (value !== "") data.append(name, value);
  }
  status.textContent = "uploading…";
  try {
    const dataset = await postFormWithProgress("/datasets", data, (fraction) => {
      $("#upload-progress").value = fraction;
    });
    status.textContent = `uploaded ${dataset.name}: its indexing is in the table below`;
    await refreshDatasets();
    schedulePoll();
  } catch (error) {
    status.textContent = "";
    showErrors(form, error, status);
  }
});

// ------------------------------------------------------------------ reductions

function reductionResult(job) {
  if (job.result) {
    const after = job.result.statistics.after || {};
    return el("td", {}, el("a", { href: "#databases", "data-database": job.result.database,
      onclick: () => selectDatabase(job.result.database) },
      `${job.result.database} v${job.result.version}`),
      ` ${dash(after.images)} images, ${dash(after.points)} points`);
  }
  return el("td", {}, job.error ? job.error.message : "–");
}

async function refreshReductions() {
  const page = await getJson("/reductions?limit=50");
  const before = new Map(state.reductions.map((j) => [j.id, j.status]));
  state.reductions = page.items;
  $("#reduction-table tbody").replaceChildren(...page.items.map((job) => el("tr", { "data-id": job.id },
    el("td", {}, job.database),
    el("td", {}, `${job.kind}, ${job.method}`),
    el("td", { class: `status ${job.status}` }, job.status),
    progressCell(job),
    reductionResult(job),
    el("td", {}, FINAL.has(job.status) ? "" : el("button", { type: "button",
      "aria-label": `cancel the reduction into ${job.database}`, onclick: () => cancelReduction(job.id) }, "Cancel")),
  )));
  if (page.items.some((j) => j.status === "succeeded" && before.has(j.id) && before.get(j.id) !== "succeeded")) {
    await refreshDatabases();
  }
  return page.items.some((j) => !FINAL.has(j.status));
}

async function cancelReduction(id) {
  try {
    await postJson(`/reductions/${id}/cancel`);
  } catch (error) {
    notice(error.message);
  }
  await refreshReductions();
}

function reductionParams(form) {
  const params = {};
  for (const input of form.querySelectorAll("[data-param]")) {
    if (input.value === "") continue;
    const type = input.dataset.type;
    // Sent as typed JSON (the API is strict): numbers stay numbers so its own range checks answer.
    params[input.dataset.param] = type === "int" || type === "float" ? Number(input.value)
      : type === "bool" ? input.value === "true" : input.value;
  }
  return params;
}

$("#reduction-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const form = event.currentTarget;
  clearErrors(form);
  const status = $("#reduction-status");
  status.textContent = "";
  const spec = {
    dataset_id: $("#reduction-dataset").value,
    database: $("#reduction-database").value,
    kind: $("#reduction-kind").value,
    method: $("#reduction-method").value,
    params: reductionParams(form),
  };
  try {
    const job = await postJson("/reductions", spec);
    status.textContent = `queued job ${job.id.slice(0, 8)}`;
    await refreshReductions();
    schedulePoll();
  } catch (error) {
    showErrors(form, error, status);
  }
});

// ------------------------------------------------------------------ databases and versions

async function versionsOf(name) {
  const list = await getJson(`/databases/${encodeURIComponent(name)}/versions`);
  state.versions[name] = list.items;
  return list.items;
}

async function refreshDatabases() {
  const list = await getJson("/databases");
  state.databases = list.items;
  for (const database of list.items) await versionsOf(database.name);
  for (const select of [$("#database-select"), $("#localize-database")]) {
    const chosen = select.value;
    select.replaceChildren(...(list.items.length ? list.items.map((d) => el("option", { value: d.name },
      `${d.name} (${d.versions} version${d.versions === 1 ? "" : "s"})`)) : [el("option", { value: "" }, "no database yet")]));
    if (list.items.some((d) => d.name === chosen)) select.value = chosen;
  }
  await renderVersions();
  renderLocalizeVersions();
  renderEvaluationVersions();
}

function statistic(version, stage, key) {
  const stats = version.statistics || {};
  return stats[stage] ? stats[stage][key] : undefined;
}

async function previewImage(version, label) {
  const img = el("img", { alt: `preview of ${version.name} version ${version.version}: ${label}`, loading: "lazy" });
  getObjectUrl(`/databases/${encodeURIComponent(version.name)}/versions/${version.version}/preview.png`)
    .then((url) => { img.src = url; })
    .catch((error) => { img.alt = `no preview: ${error.message}`; });
  return img;
}

async function download(version) {
  try {
    const url = await getObjectUrl(`/databases/${encodeURIComponent(version.name)}/versions/${version.version}/archive`);
    const link = el("a", { href: url, download: `${version.name}-v${version.version}.tar.gz` });
    document.body.append(link);
    link.click();
    link.remove();
  } catch (error) {
    notice(error.message);
  }
}

async function renderVersions() {
  const name = $("#database-select").value;
  const versions = state.versions[name] || [];
  const rows = [];
  for (const v of versions) {
    const preview = await previewImage(v, "similarity graph and point cloud");
    rows.push(el("tr", { "data-version": String(v.version) },
      el("th", { scope: "row" }, `v${v.version}`),
      el("td", {}, `${v.kind}, ${v.method}`),
      el("td", {}, `${dash(statistic(v, "before", "images"))} → ${dash(statistic(v, "after", "images"))}`),
      el("td", {}, `${dash(statistic(v, "before", "points"))} → ${dash(statistic(v, "after", "points"))}`),
      el("td", {}, dash(v.statistics.lower_bound)),
      el("td", {}, v.statistics.optimal == null ? "–" : v.statistics.optimal ? "yes" : "no"),
      el("td", {}, formatBytes(v.size_bytes)),
      el("td", {}, el("code", {}, JSON.stringify(v.params))),
      el("td", { class: "preview" }, el("button", { type: "button", class: "thumb",
        "aria-label": `show the preview of version ${v.version} large`, onclick: () => showLarge(preview) }, preview)),
      el("td", {}, el("button", { type: "button", onclick: () => download(v),
        "aria-label": `download version ${v.version} as .tar.gz` }, "Download")),
    ));
  }
  $("#version-table tbody").replaceChildren(...rows);
  for (const [index, select] of [[0, $("#compare-a")], [1, $("#compare-b")]]) {
    const chosen = select.value;
    select.replaceChildren(...versions.map((v) => el("option", { value: String(v.version) }, `v${v.version} (${v.kind}, ${v.method})`)));
    if (versions.some((v) => String(v.version) === chosen)) select.value = chosen;
    else if (versions.length) select.value = String(versions[Math.min(index, versions.length - 1)].version);
  }
  await renderCompare();
}

function showLarge(img) {
  const dialog = el("dialog", { "aria-label": img.alt },
    el("img", { src: img.src, alt: img.alt }),
    el("form", { method: "dialog" }, el("button", { autofocus: true }, "Close")));
  dialog.addEventListener("close", () => dialog.remove());
  document.body.append(dialog);
  dialog.showModal();
}

async function renderCompare() {
  const name = $("#database-select").value;
  const versions = state.versions[name] || [];
  const panels = [];
  for (const select of [$("#compare-a"), $("#compare-b")]) {
    const v = versions.find((x) => String(x.version) === select.value);
    if (!v) continue;
    panels.push(el("figure", {},
      await previewImage(v, "similarity graph and point cloud"),
      el("figcaption", {}, `v${v.version}: ${v.kind} by ${v.method}, ${dash(statistic(v, "after", "images"))} images, `
        + `${dash(statistic(v, "after", "points"))} points, ${formatBytes(v.size_bytes)}`)));
  }
  $("#compare").replaceChildren(...panels);
}

function selectDatabase(name) {
  $("#database-select").value = name;
  renderVersions();
}

$("#database-select").addEventListener("change", renderVersions);
$("#compare-a").addEventListener("change", renderCompare);
$("#compare-b").addEventListener("change", renderCompare);

// ------------------------------------------------------------------ localize

function renderLocalizeVersions() {
  const versions = state.versions[$("#localize-database").value] || [];
  const select = $("#localize-version");
  const chosen = select.value;
  select.replaceChildren(el("option", { value: "" }, "latest"),
    ...versions.map((v) => el("option", { value: String(v.version) }, `v${v.version} (${v.kind}, ${v.method})`)));
  if (versions.some((v) => String(v.version) === chosen)) select.value = chosen;
}

$("#localize-database").addEventListener("change", renderLocalizeVersions);

/** Why there is no place (or no pose): the API's `reason` when it gives one. */
function noAnswerReason(answer) {
  if (answer.reason) return answer.reason;
  return answer.match ? "no pose: too few 2D-3D inliers, or this version has no 3D points"
    : "no database image passed verification (too few two-view inliers)";
}

function loadImage(url) {
  return new Promise((resolve, reject) => {
    const image = new Image();
    image.onload = () => resolve(image);
    image.onerror = () => reject(new Error("the photo could not be shown"));
    image.src = url;
  });
}

async function drawMatches(file, answer) {
  const figure = $("#match-figure");
  const match = answer.match;
  if (!match) {
    figure.hidden = true;
    return;
  }
  const image = match.image.split("/").map(encodeURIComponent).join("/");
  const photoUrl = `/databases/${encodeURIComponent(answer.database)}/versions/${answer.version}/images/${image}?max_size=1024`;
  const [query, stored] = await Promise.all([
    loadImage(URL.createObjectURL(file)), getObjectUrl(photoUrl).then(loadImage)]);
  const height = 480;
  const queryWidth = (query.naturalWidth * height) / query.naturalHeight;
  const storedWidth = (stored.naturalWidth * height) / stored.naturalHeight;
  const canvas = $("#match-canvas");
  canvas.width = Math.round(queryWidth + storedWidth + 12);
  canvas.height = height;
  const context = canvas.getContext("2d");
  context.fillStyle = "#fff";
  context.fillRect(0, 0, canvas.width, canvas.height);
  context.drawImage(query, 0, 0, queryWidth, height);
  context.drawImage(stored, queryWidth + 12, 0, storedWidth, height);
  const pairs = match.inlier_keypoints;
  let drawn = 0;
  if (pairs) {
    // Keypoints are in each photo's original pixels; the canvas shows both at `height`.
    const sq = height / pairs.query_size[1];
    const sd = height / pairs.database_size[1];
    // Every inlier as a dot in both photos; a line for every few of them (all would hide the
    // photos), each in its own hue so that a line can be followed.
    const step = Math.max(1, Math.ceil(pairs.query.length / MAX_MATCH_LINES));
    context.lineWidth = 1.2;
    pairs.query.forEach(([qx, qy], i) => {
      const [dx, dy] = pairs.database[i];
      const a = [qx * sq, qy * sq];
      const b = [queryWidth + 12 + dx * sd, dy * sd];
      const hue = Math.round((360 * i) / pairs.query.length);
      context.fillStyle = `hsl(${hue} 90% 50%)`;
      context.fillRect(a[0] - 2, a[1] - 2, 4, 4);
      context.fillRect(b[0] - 2, b[1] - 2, 4, 4);
      if (i % step === 0) {
        context.strokeStyle = `hsl(${hue} 90% 50% / 0.85)`;
        context.beginPath();
        context.moveTo(...a);
        context.lineTo(...b);
        context.stroke();
        drawn += 1;
      }
    });
  }
  $("#match-caption").textContent = `Left: ${file.name}. Right: ${match.image} from ${answer.database} v${answer.version}`
    + (pairs ? `; ${pairs.query.length} of ${match.inliers} inliers shown as dots, ${drawn} of them as lines (inlier matches drawn).` : ".");
  figure.hidden = false;
}

/** Direction the camera looks in world coordinates: the third row of R(qvec), cam_from_world. */
function viewingDirection([w, x, y, z]) {
  return [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)];
}

const dot = (a, b) => a.reduce((sum, value, i) => sum + value * b[i], 0);

function niceStep(range) {
  const raw = range / 5;
  const power = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 5, 10].map((m) => m * power).find((step) => step >= raw) || raw;
}

/** The place from above (GET .../top-view) with the query's camera on it when it has a pose. */
async function drawTopView(answer) {
  const figure = $("#topview-figure");
  figure.hidden = true;
  if (!answer.location) return;
  let view;
  try {
    const place = encodeURIComponent(answer.location);
    view = await getJson(`/databases/${encodeURIComponent(answer.database)}/versions/${answer.version}/top-view?place=${place}`);
  } catch (error) {
    if (error.status === 422 || error.status === 404) return; // no 3D points: nothing to draw
    throw error;
  }
  const canvas = $("#topview-canvas");
  const context = canvas.getContext("2d");
  const m = { left: 56, right: 16, top: 16, bottom: 44 };
  let [[u0, v0], [u1, v1]] = view.bounds;
  const query = answer.pose ? [dot(view.basis[0], answer.pose.center), dot(view.basis[1], answer.pose.center)] : null;
  if (query) {
    u0 = Math.min(u0, query[0]); v0 = Math.min(v0, query[1]);
    u1 = Math.max(u1, query[0]); v1 = Math.max(v1, query[1]);
  }
  const pad = 0.06 * Math.max(u1 - u0, v1 - v0, 1e-9);
  u0 -= pad; u1 += pad; v0 -= pad; v1 += pad;
  const plotW = canvas.width - m.left - m.right;
  const plotH = canvas.height - m.top - m.bottom;
  // One scale for both axes: distances on the ground plane are true to each other.
  const scale = Math.min(plotW / (u1 - u0), plotH / (v1 - v0));
  const cu = (u0 + u1) / 2;
  const cv = (v0 + v1) / 2;
  const X = (u) => m.left + plotW / 2 + (u - cu) * scale;
  const Y = (v) => m.top + plotH / 2 - (v - cv) * scale;
  context.fillStyle = "#fff";
  context.fillRect(0, 0, canvas.width, canvas.height);
  context.strokeStyle = "#999";
  context.strokeRect(m.left, m.top, plotW, plotH);
  context.fillStyle = "#333";
  context.font = "12px system-ui, sans-serif";
  const uMin = cu - plotW / 2 / scale;
  const uMax = cu + plotW / 2 / scale;
  const vMin = cv - plotH / 2 / scale;
  const vMax = cv + plotH / 2 / scale;
  const step = niceStep(Math.max(uMax - uMin, vMax - vMin));
  context.textAlign = "center";
  for (let u = Math.ceil(uMin / step) * step; u <= uMax; u += step) {
    context.fillRect(X(u), m.top + plotH, 1, 5);
    context.fillText(String(+u.toFixed(6)), X(u), m.top + plotH + 17);
  }
  context.textAlign = "right";
  for (let v = Math.ceil(vMin / step) * step; v <= vMax; v += step) {
    context.fillRect(m.left - 5, Y(v), 5, 1);
    context.fillText(String(+v.toFixed(6)), m.left - 8, Y(v) + 4);
  }
  context.textAlign = "center";
  context.fillText(`ground plane, axis 1 (${view.units})`, m.left + plotW / 2, canvas.height - 6);
  context.save();
  context.translate(14, m.top + plotH / 2);
  context.rotate(-Math.PI / 2);
  context.fillText(`axis 2 (${view.units})`, 0, 0);
  context.restore();
  context.save();
  context.beginPath();
  context.rect(m.left, m.top, plotW, plotH);
  context.clip();
  context.fillStyle = "rgba(31, 119, 180, 0.55)";
  for (const [u, v] of view.points) context.fillRect(X(u) - 1, Y(v) - 1, 2, 2);
  context.fillStyle = "#555";
  for (const camera of view.cameras) {
    const [u, v] = camera.position;
    context.beginPath();
    context.moveTo(X(u), Y(v) - 5);
    context.lineTo(X(u) - 4.5, Y(v) + 4);
    context.lineTo(X(u) + 4.5, Y(v) + 4);
    context.fill();
  }
  if (query) {
    const d = viewingDirection(answer.pose.qvec);
    const du = dot(view.basis[0], d);
    const dv = dot(view.basis[1], d);
    const length = Math.hypot(du, dv) || 1;
    const arrow = 40;
    context.strokeStyle = "#d62728";
    context.lineWidth = 2.5;
    context.beginPath();
    context.moveTo(X(query[0]), Y(query[1]));
    context.lineTo(X(query[0]) + (du / length) * arrow, Y(query[1]) - (dv / length) * arrow);
    context.stroke();
    context.fillStyle = "#d62728";
    context.beginPath();
    context.arc(X(query[0]), Y(query[1]), 7, 0, 2 * Math.PI);
    context.fill();
  }
  context.restore();
  $("#topview-caption").textContent = `${view.place} from above: ${view.points.length} of its ${view.points_total} `
    + `points (blue), ${view.cameras.length} database cameras (grey triangles)`
    + (query ? `, and this photo's camera at (${query.map((c) => c.toFixed(2)).join(", ")}) looking along the red line.`
      : "; this photo has no pose, so its camera is not shown.");
  figure.hidden = false;
}

async function localize(file) {
  const zone = $("#drop-zone");
  $(".error", zone).textContent = "";
  const answerNode = $("#localize-answer");
  answerNode.replaceChildren(el("p", {}, `localizing ${file.name}…`));
  const data = new FormData();
  data.append("image", file, file.name);
  data.append("database", $("#localize-database").value);
  if ($("#localize-version").value) data.append("version", $("#localize-version").value);
  data.append("inlier_keypoints", "true");
  let answer;
  try {
    answer = await postForm("/localize", data);
  } catch (error) {
    answerNode.replaceChildren();
    $(".error", zone).textContent = error instanceof ApiError && error.field ? `${error.field}: ${error.message}` : error.message;
    return;
  }
  const match = answer.match;
  const pose = answer.pose;
  answerNode.replaceChildren(
    el("p", { class: "place" }, "Place: ", el("strong", { id: "localize-place" }, answer.location || "not recognized")),
    el("dl", { class: "facts" },
      el("dt", {}, "Matched photo"), el("dd", {}, match ? match.image : "–"),
      el("dt", {}, "Retrieval score"), el("dd", {}, match ? match.score.toFixed(3) : "–"),
      el("dt", {}, "Inliers"), el("dd", {}, match ? `${match.inliers} (ratio ${match.inlier_ratio.toFixed(2)})` : "–"),
      el("dt", {}, "Pose"), el("dd", {}, pose ? `camera at (${pose.center.map((c) => c.toFixed(2)).join(", ")}), ${pose.inliers} inliers` : "–"),
      el("dt", {}, "Version"), el("dd", {}, `${answer.database} v${answer.version}`),
      el("dt", {}, "Time"), el("dd", {}, `${Math.round(answer.timing_ms.total)} ms`),
    ),
    (!answer.location || !pose) ? el("p", { class: "reason", id: "localize-reason" }, `Why: ${noAnswerReason(answer)}`) : null,
  );
  try {
    await drawMatches(file, answer);
  } catch (error) {
    $("#match-caption").textContent = error.message;
  }
  try {
    await drawTopView(answer);
  } catch (error) {
    notice(error.message);
  }
}

$("#localize-photo").addEventListener("change", (event) => {
  if (event.target.files[0]) localize(event.target.files[0]);
});
const zone = $("#drop-zone");
zone.addEventListener("dragover", (event) => {
  event.preventDefault();
  zone.classList.add("over");
});
zone.addEventListener("dragleave", () => zone.classList.remove("over"));
zone.addEventListener("drop", (event) => {
  event.preventDefault();
  zone.classList.remove("over");
  if (event.dataTransfer.files[0]) localize(event.dataTransfer.files[0]);
});

// ------------------------------------------------------------------ evaluations

function renderEvaluationVersions() {
  const holder = $("#evaluation-versions");
  const checked = new Set([...holder.querySelectorAll("input:checked")].map((i) => i.value));
  const boxes = [];
  for (const [name, versions] of Object.entries(state.versions)) {
    for (const v of versions) {
      const value = `${name}:${v.version}`;
      const id = `evaluate-${name}-${v.version}`;
      boxes.push(el("span", { class: "check" },
        el("input", { type: "checkbox", id, value, checked: checked.has(value) }),
        el("label", { for: id }, `${name} v${v.version} (${v.kind}, ${v.method})`)));
    }
  }
  holder.replaceChildren(...(boxes.length ? boxes : [el("span", {}, "no version yet")]));
}

async function refreshEvaluations() {
  const page = await getJson("/evaluations?limit=50");
  state.evaluations = page.items;
  $("#evaluation-table tbody").replaceChildren(...page.items.map((job) => el("tr", { "data-id": job.id },
    el("td", {}, job.versions.map((v) => `${v.database} v${v.version}`).join(", ")),
    el("td", {}, String(job.queries)),
    el("td", { class: `status ${job.status}` }, job.status),
    progressCell(job),
    el("td", {}, job.result ? el("button", { type: "button", onclick: () => renderReport(job),
      "aria-label": `show the report of evaluation ${job.id.slice(0, 8)}` }, "Report") : dash(job.error && job.error.message)),
  )));
  return page.items.some((j) => !FINAL.has(j.status));
}

$("#evaluation-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const form = event.currentTarget;
  clearErrors(form);
  const status = $("#evaluation-status");
  status.textContent = "";
  const file = $("#evaluation-archive").files[0];
  const data = new FormData();
  if (file) data.append("archive", file, file.name);
  for (const box of $("#evaluation-versions").querySelectorAll("input:checked")) data.append("versions", box.value);
  if ($("#evaluation-inliers").value) data.append("min_registered_inliers", $("#evaluation-inliers").value);
  try {
    const job = await postForm("/evaluations", data);
    status.textContent = `queued evaluation ${job.id.slice(0, 8)}`;
    await refreshEvaluations();
    schedulePoll();
  } catch (error) {
    showErrors(form, error, status);
  }
});

const SVG = "http://www.w3.org/2000/svg";
function svg(tag, attributes = {}, ...children) {
  const node = document.createElementNS(SVG, tag);
  for (const [name, value] of Object.entries(attributes)) node.setAttribute(name, value);
  node.append(...children);
  return node;
}

/** Stacked bars: correct / wrong / not localized queries per version (Havlena Table 1). */
function outcomeChart(evaluations) {
  const width = 560;
  const bar = 26;
  const height = evaluations.length * (bar + 14) + 40;
  const chart = svg("svg", { viewBox: `0 0 ${width} ${height}`, role: "img", class: "chart",
    "aria-label": "queries correctly, wrongly and not localized per version" });
  const left = 130;
  const scale = (width - left - 20) / Math.max(1, ...evaluations.map((e) => e.queries));
  evaluations.forEach((e, i) => {
    const y = 10 + i * (bar + 14);
    chart.append(svg("text", { x: left - 6, y: y + bar / 2 + 4, "text-anchor": "end" }, `${e.database} v${e.version}`));
    let x = left;
    for (const [key, colour] of [["correctly_localized", "#2ca02c"], ["wrongly_localized", "#d62728"], ["not_localized", "#bbbbbb"]]) {
      const w = e[key] * scale;
      chart.append(svg("rect", { x, y, width: w, height: bar, fill: colour }, svg("title", {}, `${key.replace("_", " ")}: ${e[key]}`)));
      if (e[key]) chart.append(svg("text", { x: x + w / 2, y: y + bar / 2 + 4, "text-anchor": "middle", class: "on-bar" }, String(e[key])));
      x += w;
    }
  });
  const legendY = height - 12;
  [["correct", "#2ca02c"], ["wrong", "#d62728"], ["not localized", "#bbbbbb"]].forEach(([label, colour], i) => {
    chart.append(svg("rect", { x: left + i * 130, y: legendY - 10, width: 12, height: 12, fill: colour }));
    chart.append(svg("text", { x: left + i * 130 + 16, y: legendY }, label));
  });
  return chart;
}

/** Correctly localized queries against database size in images (Havlena Tables 1-2). */
function sizeChart(evaluations) {
  const width = 560;
  const height = 260;
  const m = { left: 50, right: 44, top: 20, bottom: 40 };
  const chart = svg("svg", { viewBox: `0 0 ${width} ${height}`, role: "img", class: "chart",
    "aria-label": "correctly localized queries against database size in images" });
  const maxX = Math.max(1, ...evaluations.map((e) => e.size.images));
  const maxY = Math.max(1, ...evaluations.map((e) => e.queries));
  const x = (v) => m.left + (v / maxX) * (width - m.left - m.right);
  const y = (v) => height - m.bottom - (v / maxY) * (height - m.top - m.bottom);
  chart.append(svg("line", { x1: m.left, y1: y(0), x2: width - m.right, y2: y(0), stroke: "#333" }));
  chart.append(svg("line", { x1: m.left, y1: y(0), x2: m.left, y2: y(maxY), stroke: "#333" }));
  chart.append(svg("text", { x: (width + m.left) / 2, y: height - 8, "text-anchor": "middle" }, "database size (images)"));
  chart.append(svg("text", { x: 14, y: height / 2, transform: `rotate(-90 14 ${height / 2})`, "text-anchor": "middle" }, "correct queries"));
  for (const tick of [0, maxX]) chart.append(svg("text", { x: x(tick), y: y(0) + 16, "text-anchor": "middle" }, String(tick)));
  for (const tick of [0, maxY]) chart.append(svg("text", { x: m.left - 6, y: y(tick) + 4, "text-anchor": "end" }, String(tick)));
  for (const e of evaluations) {
    chart.append(svg("circle", { cx: x(e.size.images), cy: y(e.correctly_localized), r: 6, fill: "#1f77b4" },
      svg("title", {}, `${e.database} v${e.version}: ${e.correctly_localized} of ${e.queries} with ${e.size.images} images`)));
    chart.append(svg("text", { x: x(e.size.images) + 9, y: y(e.correctly_localized) - 6 }, `v${e.version}`));
  }
  return chart;
}

function renderReport(job) {
  const evaluations = job.result.evaluations;
  const quartiles = (q) => (q ? `${q.q1.toFixed(3)} / ${q.median.toFixed(3)} / ${q.q3.toFixed(3)}` : "–");
  const p = (t, key) => (t && t[key] !== undefined ? `${Math.round(t[key])}` : "–");
  $("#evaluation-report").replaceChildren(
    el("h3", {}, `Report of evaluation ${job.id.slice(0, 8)} (${job.queries} queries)`),
    el("div", { class: "table-wrap" }, el("table", {},
      el("caption", {}, "Per version"),
      el("thead", {}, el("tr", {}, ...["Version", "Images", "Points", "Size", "Correct", "Wrong", "Not localized",
        "Registered", "Position error q1/median/q3", "Rotation error (deg)", "Time p50 / p90 (ms)"].map((h) => el("th", { scope: "col" }, h)))),
      el("tbody", {}, ...evaluations.map((e) => el("tr", {},
        el("th", { scope: "row" }, `${e.database} v${e.version}`),
        el("td", {}, String(e.size.images)), el("td", {}, String(e.size.points)), el("td", {}, formatBytes(e.size.bytes)),
        el("td", {}, String(e.correctly_localized)), el("td", {}, String(e.wrongly_localized)),
        el("td", {}, String(e.not_localized)), el("td", {}, String(e.registered)),
        el("td", {}, quartiles(e.position_error)), el("td", {}, quartiles(e.rotation_error_deg)),
        el("td", {}, `${p(e.timing_ms.total, "p50")} / ${p(e.timing_ms.total, "p90")}`)))))),
    el("div", { class: "pair" },
      el("figure", {}, outcomeChart(evaluations), el("figcaption", {}, "Place recognition per version")),
      el("figure", {}, sizeChart(evaluations), el("figcaption", {}, "Correct queries against size"))),
  );
}

// ------------------------------------------------------------------ polling, routing, key

let pollTimer = null;
function schedulePoll() {
  if (pollTimer) return;
  pollTimer = setTimeout(async () => {
    pollTimer = null;
    try {
      const active = await Promise.all([refreshDatasets(), refreshReductions(), refreshEvaluations()]);
      if (active.some(Boolean)) schedulePoll();
    } catch (error) {
      notice(error.message);
      schedulePoll();
    }
  }, POLL_MS);
}

function showSection() {
  const id = (location.hash || "#datasets").slice(1);
  for (const section of document.querySelectorAll("main > section")) section.hidden = section.id !== id;
  for (const link of document.querySelectorAll("nav a")) {
    if (link.getAttribute("href") === `#${id}`) link.setAttribute("aria-current", "page");
    else link.removeAttribute("aria-current");
  }
}
window.addEventListener("hashchange", showSection);

async function refreshAll() {
  notice("");
  try {
    await Promise.all([refreshDatasets(), refreshReductions(), refreshEvaluations(), refreshDatabases()]);
    schedulePoll();
  } catch (error) {
    notice(error.status === 401 || error.status === 403
      ? `${error.message}: enter an API key above` : error.message);
  }
}

const keyInput = $("#api-key");
keyInput.value = apiKey();
keyInput.addEventListener("change", () => {
  setApiKey(keyInput.value.trim());
  refreshAll();
});
$("#key-form").addEventListener("submit", (event) => event.preventDefault());

showSection();
refreshAll();
