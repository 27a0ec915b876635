// Open a fabgen report.html in headless Chromium and print what a person would see.
//
//   node tests/js/render_report.mjs REPORT.html OUT_DIR [CHROMIUM]
//
// No network: every request that is not file:// is aborted and recorded. Takes a screenshot
// of the 3D view, moves the fold angle with window.fabgen.setFoldAngle and with an input event
// on the slider, takes more, and compares them pixel by pixel (decoded in a blank page). Writes
// OUT_DIR/page.png, view_a.png ... view_e.png and prints one JSON line on stdout.
// Exit 0 when the page was opened (the caller judges the JSON), 1 on any exception, 2 on usage.

import fs from "node:fs";
import path from "node:path";
import { pathToFileURL } from "node:url";
import { chromium } from "playwright-core";

const [htmlPath, outDir, exe = process.env.FABGEN_CHROMIUM || "/usr/bin/chromium"] =
	process.argv.slice(2);
if (!htmlPath || !outDir) {
	console.error("usage: node render_report.mjs REPORT.html OUT_DIR [CHROMIUM]");
	process.exit(2);
}

// pixels whose largest channel difference exceeds `threshold`, and non-background pixels
async function comparePngs(page, a, b, threshold = 24) {
	return page.evaluate(async ([a64, b64, thr]) => {
		const decode = async (b64) => {
			const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
			const bmp = await createImageBitmap(new Blob([bytes], { type: "image/png" }));
			const c = new OffscreenCanvas(bmp.width, bmp.height);
			const g = c.getContext("2d");
			g.drawImage(bmp, 0, 0);
			return g.getImageData(0, 0, bmp.width, bmp.height);
		};
		const [A, B] = [await decode(a64), await decode(b64)];
		if (A.width !== B.width || A.height !== B.height) return { sameSize: false };
		const bg = [A.data[0], A.data[1], A.data[2]]; // top-left corner: the background
		let differ = 0, inkA = 0, inkB = 0, colours = new Set();
		for (let k = 0; k < A.data.length; k += 4) {
			let d = 0, ea = 0, eb = 0;
			for (let c = 0; c < 3; c++) {
				d = Math.max(d, Math.abs(A.data[k + c] - B.data[k + c]));
				ea = Math.max(ea, Math.abs(A.data[k + c] - bg[c]));
				eb = Math.max(eb, Math.abs(B.data[k + c] - bg[c]));
			}
			if (d > thr) differ++;
			if (ea > thr) inkA++;
			if (eb > thr) inkB++;
			if (colours.size < 5000) colours.add((A.data[k] << 16) | (A.data[k + 1] << 8) | A.data[k + 2]);
		}
		const n = A.width * A.height;
		return {
			sameSize: true, width: A.width, height: A.height,
			differFraction: differ / n, inkA: inkA / n, inkB: inkB / n, coloursA: colours.size,
		};
	}, [a.toString("base64"), b.toString("base64"), threshold]);
}

// pixels of the colliding-panel colour (magenta, at any shade)
async function magentaPixels(page, png) {
	return page.evaluate(async (b64) => {
		const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
		const bmp = await createImageBitmap(new Blob([bytes], { type: "image/png" }));
		const g = new OffscreenCanvas(bmp.width, bmp.height).getContext("2d");
		g.drawImage(bmp, 0, 0);
		const d = g.getImageData(0, 0, bmp.width, bmp.height).data;
		let n = 0;
		for (let k = 0; k < d.length; k += 4) {
			const [r, gr, b] = [d[k], d[k + 1], d[k + 2]];
			if (r > 100 && b > 80 && gr < 0.5 * Math.min(r, b)) n++;
		}
		return n;
	}, png.toString("base64"));
}

const result = { consoleErrors: [], pageErrors: [], requests: [], blocked: [] };
let browser;
try {
	fs.mkdirSync(outDir, { recursive: true });
	browser = await chromium.launch({
		executablePath: exe,
		headless: true,
		args: [
			"--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
			"--disable-background-networking", "--disable-component-update", "--disable-sync",
		], // headless, and a fresh temporary --user-data-dir: playwright adds both
	});
	const context = await browser.newContext({
		viewport: { width: 1360, height: 1000 }, deviceScaleFactor: 1, offline: true,
	});
	await context.route("**/*", (route) => {
		const url = route.request().url();
		if (url.startsWith("file:")) return route.continue();
		result.blocked.push(url);
		return route.abort();
	});
	const page = await context.newPage();
	page.on("console", (m) => { if (m.type() === "error") result.consoleErrors.push(m.text()); });
	page.on("pageerror", (e) => result.pageErrors.push(String(e && e.stack || e)));
	page.on("request", (r) => result.requests.push(r.url()));

	await page.goto(pathToFileURL(path.resolve(htmlPath)).href, { waitUntil: "load" });
	await page.waitForFunction(() => document.body.dataset.ready === "1", null, { timeout: 15000 });
	const api = await page.evaluate(() => ({
		ready: window.fabgen && window.fabgen.ready,
		statesCount: window.fabgen && window.fabgen.statesCount,
		designed: window.fabgen && window.fabgen.designedAngle,
		angle: window.fabgen && window.fabgen.foldAngle(),
		slider: (() => { const s = document.getElementById("fg-slider"); return [+s.min, +s.max]; })(),
	}));
	result.api = api;
	const view = page.locator("#fg-canvas");
	await page.screenshot({ path: path.join(outDir, "page.png"), fullPage: true });
	const a = await view.screenshot({ path: path.join(outDir, "view_a.png") });

	// the API: to a nearly flat state
	const [lo, hi] = api.slider;
	result.setTo = await page.evaluate((d) => window.fabgen.setFoldAngle(d), lo + 0.1 * (hi - lo));
	const b = await view.screenshot({ path: path.join(outDir, "view_b.png") });

	// the slider as a person moves it: to nearly folded, via an input event
	result.sliderTo = await page.evaluate((d) => {
		const s = document.getElementById("fg-slider");
		s.value = String(d);
		s.dispatchEvent(new Event("input", { bubbles: true }));
		return window.fabgen.foldAngle();
	}, lo + 0.9 * (hi - lo));
	const c = await view.screenshot({ path: path.join(outDir, "view_c.png") });

	// orbit by dragging and zoom by wheel
	const box = await view.boundingBox();
	await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
	await page.mouse.down();
	await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 40, { steps: 6 });
	await page.mouse.up();
	await page.mouse.wheel(0, -300);
	const d = await view.screenshot({ path: path.join(outDir, "view_d.png") });

	// play for a moment
	await page.click("#fg-play");
	await page.waitForTimeout(400);
	await page.click("#fg-play");
	result.afterPlay = await page.evaluate(() => window.fabgen.foldAngle());

	// fully folded: where a sweep says panels collide, they are highlighted
	await page.evaluate((d) => window.fabgen.setFoldAngle(d), hi);
	const e = await view.screenshot({ path: path.join(outDir, "view_e.png") });
	result.marks = await page.evaluate(() => ({
		hit: document.querySelectorAll("#fg-marks .fg-hit-band").length,
		free: document.querySelectorAll("#fg-marks .fg-free-band").length,
		designed: document.querySelectorAll("#fg-marks .fg-dmark").length,
		ticks: document.querySelectorAll("#fg-marks .fg-tick").length,
	}));

	await page.evaluate((d) => window.fabgen.setFoldAngle(d), api.designed);
	await page.screenshot({ path: path.join(outDir, "page_designed.png"), fullPage: true });

	const blank = await context.newPage();
	await blank.goto("about:blank");
	result.ab = await comparePngs(blank, a, b);
	result.bc = await comparePngs(blank, b, c);
	result.cd = await comparePngs(blank, c, d);
	result.highlighted = await magentaPixels(blank, e);
	await browser.close();
	browser = undefined;
	console.log(JSON.stringify(result));
} catch (err) {
	console.error(err && err.stack || String(err));
	console.error(JSON.stringify({ pageErrors: result.pageErrors, consoleErrors: result.consoleErrors }));
	process.exitCode = 1;
} finally {
	if (browser) await browser.close();
}
