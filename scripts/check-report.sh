#!/usr/bin/env bash
# Opens a run's report.html in headless Chromium as a reader would and fails when an element is
# missing (a snapshot's scale bar or robot numbers, the formation markers on the time charts
# among them), when any chart text renders smaller than MIN_PX CSS pixels at 100 % zoom, or when
# the events table shows program text (Rust debug output) instead of words. Writes a screenshot of
# the page beside the check's output for a person to look at.
#
# Usage: scripts/check-report.sh RUN_DIR|REPORT.html [MIN_PX (default 12)]
# Needs Debian's `chromium` (apt-get install chromium); not part of CI's default test run.
set -euo pipefail

report=${1:?usage: scripts/check-report.sh RUN_DIR|REPORT.html [MIN_PX]}
[ -d "$report" ] && report=$report/report.html
min_px=${2:-12}
[ -f "$report" ] || { echo "no report at $report" >&2; exit 2; }
browser=$(command -v chromium || command -v chromium-browser || true)
[ -n "$browser" ] || { echo "chromium is not installed (apt-get install chromium)" >&2; exit 2; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
page=$work/report.html
# The probe runs in the page after it loaded and writes its verdict into the DOM.
probe=$(cat <<'JS'
(function () {
  const MIN = __MIN_PX__;
  const problems = [];
  const need = ["#summary table", "#metrics table", "#snapshots svg", "#path-error-chart svg",
    "#heading-error-chart svg", "#modes svg", "#modes .legend", "#forces svg", "#events table",
    "#animation canvas"];
  for (const sel of need) if (!document.querySelector(sel)) problems.push("missing " + sel);
  let texts = 0, smallest = Infinity;
  for (const svg of document.querySelectorAll("svg")) {
    const w = svg.width.baseVal.value;
    const scale = w > 0 ? svg.getBoundingClientRect().width / w : 1;
    for (const t of svg.querySelectorAll("text")) {
      if (!t.textContent.trim()) continue;
      const px = parseFloat(getComputedStyle(t).fontSize) * scale;
      texts++;
      smallest = Math.min(smallest, px);
      if (px < MIN) problems.push("text \"" + t.textContent.trim().slice(0, 30) + "\" at " + px.toFixed(1) + " px");
    }
  }
  if (texts === 0) problems.push("no chart text at all");
  const debug = /[A-Z][A-Za-z]+ \{|Some\(|\bNone\b|[A-Z][a-z]+[A-Z][A-Za-z]*\(/;
  for (const td of document.querySelectorAll("#events td")) {
    if (debug.test(td.textContent)) { problems.push("program text in the events table: " + td.textContent.slice(0, 80)); break; }
  }
  // Every snapshot: a scale bar's length in words and each robot's number beside it.
  const snaps = document.querySelectorAll("#snapshots svg");
  snaps.forEach((svg, k) => {
    const words = Array.from(svg.querySelectorAll("text"), t => t.textContent.trim());
    if (!words.some(w => /^\d+(\.\d+)? (cm|m)$/.test(w))) problems.push("snapshot " + k + " has no scale bar");
    if (!words.includes("0")) problems.push("snapshot " + k + " has no robot numbers");
  });
  // The run's formation adoptions are marked on the time charts (with their legend entry).
  const formations = Array.from(document.querySelectorAll("#events td")).some(td => /formation/.test(td.textContent));
  for (const sel of ["#path-error-chart", "#heading-error-chart"]) {
    const el = document.querySelector(sel);
    if (formations && el && !/formation adopted/.test(el.textContent)) problems.push(sel + " does not mark the formation adoptions");
  }
  for (const sel of ["#path-error-chart", "#heading-error-chart", "#forces"]) {
    const el = document.querySelector(sel);
    if (el && !/t \[s\]/.test(el.textContent)) problems.push(sel + " has no time axis label");
  }
  const out = document.createElement("pre");
  out.id = "report-check";
  out.textContent = (problems.length ? "CHECK FAIL\n" + problems.slice(0, 40).join("\n")
    : "CHECK OK") + "\n" + texts + " chart texts, smallest " + smallest.toFixed(1) + " px";
  document.body.appendChild(out);
})();
JS
)
MIN_PX=$min_px PROBE=$probe python3 -c '
import os, sys
text = open(sys.argv[1], encoding="utf-8").read()
probe = os.environ["PROBE"].replace("__MIN_PX__", os.environ["MIN_PX"])
open(sys.argv[2], "w", encoding="utf-8").write(text.replace("</body>", "<script>" + probe + "</script></body>"))
' "$report" "$page"

flags=(--headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking
  --disable-component-update --disable-sync --user-data-dir="$work/profile"
  --window-size=1300,900 --virtual-time-budget=5000)
"$browser" "${flags[@]}" --dump-dom "file://$page" 2>/dev/null > "$work/dom.html"
shot=${SCREENSHOT:-$(dirname "$report")/report-check.png}
"$browser" "${flags[@]}" --window-size=1300,4200 --screenshot="$shot" "file://$report" >/dev/null 2>&1 || true

verdict=$(python3 -c 'import html,re,sys; m=re.search(r"<pre id=\"report-check\">(.*?)</pre>", sys.stdin.read(), re.S); print(html.unescape(m.group(1)) if m else "CHECK FAIL\nthe probe did not run")' < "$work/dom.html")
echo "$verdict"
echo "screenshot: $shot"
case $verdict in "CHECK OK"*) exit 0 ;; *) exit 1 ;; esac
