// Watch a `fabgen view` page in headless Chromium while the config file is edited.
//
//   node tests/js/view_live.mjs PLAN.json [CHROMIUM]
//
// PLAN.json: {"url": ..., "config": PATH, "report": PATH of report.html on disk,
//             "steps": [{"write": TEXT or null, "save": "inplace"|"rename", "expect": [TEXT...]}]}
// Opens the URL once and never reloads or navigates it: for each step the driver writes the
// config (in place, or to a temporary file renamed over it, as many editors save), then waits
// until the page shows a newer build whose text holds every `expect` string. Prints one JSON
// line: per step the build number the page shows, its heading, the page loads so far (the
// page's own reloads), the sha256 of report.html on disk, and the elapsed time.
// Exit 0 when every step was seen, 1 on any exception or timeout, 2 on usage.

import crypto from "node:crypto";
import fs from "node:fs";
import { chromium } from "playwright-core";

const [planPath, exe = process.env.FABGEN_CHROMIUM || "/usr/bin/chromium"] = process.argv.slice(2);
if (!planPath) {
	console.error("usage: node view_live.mjs PLAN.json [CHROMIUM]");
	process.exit(2);
}
const plan = JSON.parse(fs.readFileSync(planPath, "utf8"));
const TIMEOUT = plan.timeout_ms || 120000;

function save(path, text, how) {
	if (how === "rename") {
		const tmp = `${path}.saving`;
		fs.writeFileSync(tmp, text);
		fs.renameSync(tmp, path);
	} else {
		fs.writeFileSync(path, text);
	}
}

function sha(path) {
	return fs.existsSync(path)
		? crypto.createHash("sha256").update(fs.readFileSync(path)).digest("hex")
		: null;
}

const result = { steps: [], pageErrors: [], consoleErrors: [], requests: [] };
let browser;
try {
	browser = await chromium.launch({
		executablePath: exe,
		headless: true,
		args: ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking"],
	});
	const context = await browser.newContext({ viewport: { width: 1200, height: 900 } });
	const origin = new URL(plan.url).origin;
	await context.route("**/*", (route) => {
		const url = route.request().url();
		if (url.startsWith(origin)) return route.continue();
		result.requests.push(url); // anything else is a bug: the page is self-contained
		return route.abort();
	});
	const page = await context.newPage();
	let loads = 0;
	page.on("load", () => loads++);
	page.on("pageerror", (e) => result.pageErrors.push(String((e && e.stack) || e)));
	page.on("console", (m) => { if (m.type() === "error") result.consoleErrors.push(m.text()); });
	const start = Date.now();
	await page.goto(plan.url, { waitUntil: "load" });

	let seen = -1;
	for (const step of plan.steps) {
		if (step.write !== null && step.write !== undefined) save(plan.config, step.write, step.save);
		// a newer build than the last step's, showing every expected text
		await page.waitForFunction(
			([after, expect]) => {
				const b = Number(document.documentElement.dataset.fabgenBuild);
				const text = document.body ? document.body.innerText : "";
				return b > after && expect.every((e) => text.includes(e));
			},
			[seen, step.expect],
			{ timeout: TIMEOUT, polling: 100 },
		);
		const shown = await page.evaluate(() => ({
			build: Number(document.documentElement.dataset.fabgenBuild),
			heading: (document.querySelector("h1") || {}).textContent || "",
			refusal: (document.getElementById("fg-refusal") || {}).textContent || null,
			subtitle: (document.querySelector(".fg-sub") || {}).textContent || null,
			hasViewer: !!document.getElementById("fg-canvas"),
		}));
		seen = shown.build;
		result.steps.push({ ...shown, loads, report_sha: sha(plan.report), ms: Date.now() - start });
	}
	await browser.close();
	browser = undefined;
	console.log(JSON.stringify(result));
} catch (err) {
	console.error((err && err.stack) || String(err));
	console.error(JSON.stringify(result));
	process.exitCode = 1;
} finally {
	if (browser) await browser.close();
}
