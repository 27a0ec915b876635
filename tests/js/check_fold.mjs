// Load a fabgen FOLD file with rabbit-ear and print what rabbit-ear makes of it.
//
//   node tests/js/check_fold.mjs FILE.fold
//
// Prints one JSON line on stdout. Exit 0 when the file was read and checked
// (violations are reported in the JSON, the caller decides), 1 on any
// exception, 2 on bad usage.
//
// Everything named ear.* below is rabbit-ear's own code (version pinned in
// package.json). The only arithmetic of ours is the rigid alignment (Horn's
// quaternion method) used to compare rabbit-ear's folding of the crease
// pattern with the 3D coordinates stored in each frame.

import fs from "node:fs";
import ear from "rabbit-ear";

const KAWASAKI_TOL_RAD = 1e-6; // alternating sector sum difference
const FOLDABILITY_TOL = 1e-6; // sum |R1 R2 ... Rn - I| over the 3x3 entries
const COORD_TOL_MM = 1e-6; // rabbit-ear folded vs stored coordinates

// the rabbit-ear that was actually imported (its exports map hides package.json)
const reVersion = () => {
	try {
		const entry = new URL(import.meta.resolve("rabbit-ear"));
		for (let dir = new URL(".", entry); dir.pathname !== "/"; dir = new URL("..", dir)) {
			const pkg = new URL("package.json", dir);
			if (fs.existsSync(pkg)) {
				const json = JSON.parse(fs.readFileSync(pkg, "utf8"));
				if (json.name === "rabbit-ear") return json.version;
			}
		}
	} catch { /* reported as null */ }
	return null;
};

// ---- rigid alignment (Horn 1987): best proper rotation + translation ----
const jacobiEigen = (A) => {
	const n = A.length;
	const a = A.map(r => r.slice());
	const v = a.map((_, i) => a.map((__, j) => (i === j ? 1 : 0)));
	for (let sweep = 0; sweep < 100; sweep += 1) {
		let off = 0;
		for (let p = 0; p < n; p += 1) for (let q = p + 1; q < n; q += 1) off += a[p][q] ** 2;
		if (off < 1e-30) break;
		for (let p = 0; p < n; p += 1) {
			for (let q = p + 1; q < n; q += 1) {
				if (Math.abs(a[p][q]) < 1e-300) continue;
				const theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
				const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
				const c = 1 / Math.sqrt(t * t + 1);
				const s = t * c;
				for (let k = 0; k < n; k += 1) {
					const akp = a[k][p]; const akq = a[k][q];
					a[k][p] = c * akp - s * akq; a[k][q] = s * akp + c * akq;
				}
				for (let k = 0; k < n; k += 1) {
					const apk = a[p][k]; const aqk = a[q][k];
					a[p][k] = c * apk - s * aqk; a[q][k] = s * apk + c * aqk;
				}
				for (let k = 0; k < n; k += 1) {
					const vkp = v[k][p]; const vkq = v[k][q];
					v[k][p] = c * vkp - s * vkq; v[k][q] = s * vkp + c * vkq;
				}
			}
		}
	}
	return { values: a.map((r, i) => r[i]), vectors: v };
};

// max distance between Q and the best rigid (proper) motion of P onto Q
const alignedMaxDeviation = (P, Q) => {
	const n = P.length;
	const mean = X => [0, 1, 2].map(k => X.reduce((s, x) => s + x[k], 0) / n);
	const cp = mean(P); const cq = mean(Q);
	const p = P.map(x => x.map((c, k) => c - cp[k]));
	const q = Q.map(x => x.map((c, k) => c - cq[k]));
	const S = [0, 1, 2].map(i => [0, 1, 2].map(j => p.reduce((s, x, m) => s + x[i] * q[m][j], 0)));
	const [[xx, xy, xz], [yx, yy, yz], [zx, zy, zz]] = S;
	const N = [
		[xx + yy + zz, yz - zy, zx - xz, xy - yx],
		[yz - zy, xx - yy - zz, xy + yx, zx + xz],
		[zx - xz, xy + yx, -xx + yy - zz, yz + zy],
		[xy - yx, zx + xz, yz + zy, -xx - yy + zz],
	];
	const { values, vectors } = jacobiEigen(N);
	const best = values.indexOf(Math.max(...values));
	const [w, x, y, z] = vectors.map(r => r[best]);
	const R = [
		[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
		[2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
		[2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
	];
	return p.reduce((worst, pt, m) => {
		const r = R.map(row => row[0] * pt[0] + row[1] * pt[1] + row[2] * pt[2]);
		return Math.max(worst, Math.hypot(r[0] - q[m][0], r[1] - q[m][1], r[2] - q[m][2]));
	}, 0);
};

// vertex ids of each sheet (fabgen:face_sheet; one sheet if absent)
const verticesBySheet = (fold) => {
	const sheetOf = fold["fabgen:face_sheet"] || fold.faces_vertices.map(() => 0);
	const sets = new Map();
	fold.faces_vertices.forEach((face, f) => {
		if (!sets.has(sheetOf[f])) sets.set(sheetOf[f], new Set());
		face.forEach(v => sets.get(sheetOf[f]).add(v));
	});
	return [...sets.keys()].sort((a, b) => a - b).map(k => [...sets.get(k)].sort((a, b) => a - b));
};

const finiteMax = arr => arr.reduce((m, x) => (Number.isFinite(x) ? Math.max(m, Math.abs(x)) : m), 0);
const R2D = 180 / Math.PI;

const checkFrame = (fold, cp, frameNumber) => {
	// rabbit-ear's frame numbering: 0 = top level, i = file_frames[i - 1]
	const frame = ear.graph.flattenFrame(fold, frameNumber);
	const coords = frame.vertices_coords || [];
	const is3D = coords.length > 0 && coords.every(c => c.length === 3 && c.every(Number.isFinite));
	// rabbit-ear folds the 2D crease pattern with this frame's fold angles
	const withAngles = { ...cp, edges_foldAngle: frame.edges_foldAngle };
	const folded = ear.graph.makeVerticesCoords3DFolded(withAngles);
	const foldability = ear.singleVertex.verticesFoldability(withAngles);
	const result = {
		frame: frameNumber,
		file_frames_index: frameNumber - 1,
		title: frame.frame_title,
		classes: frame.frame_classes,
		vertices: ear.graph.countVertices(frame),
		edges: ear.graph.countEdges(frame),
		faces: ear.graph.countFaces(frame),
		coords_3d: is3D,
		validate_errors: ear.graph.validate(frame),
		foldability_max: finiteMax(foldability),
		foldability_violations: foldability
			.map((d, v) => ({ vertex: v, value: d }))
			.filter(({ value }) => !(Math.abs(value) < FOLDABILITY_TOL)),
	};
	if (is3D && folded.length === coords.length) {
		// rabbit-ear folds each sheet (a separate component of the pattern) on its own,
		// so each sheet is aligned on its own; the glue between them is fabgen's business
		const sheets = verticesBySheet(fold);
		const pick = (X, ids) => ids.map(i => X[i]);
		const worst = mirror => Math.max(...sheets.map(ids => alignedMaxDeviation(
			pick(mirror ? folded.map(([a, b, c]) => [a, b, -c]) : folded, ids), pick(coords, ids))));
		result.rabbit_ear_fold_max_dev_mm = worst(false);
		result.rabbit_ear_fold_mirrored_max_dev_mm = worst(true);
	}
	return result;
};

const main = (path) => {
	const fold = JSON.parse(fs.readFileSync(path, "utf8"));
	// as the file is (nothing derived yet)
	const rawErrors = ear.graph.validate(fold);
	// the crease pattern as a rabbit-ear graph: frame 0, populated
	// (vertices_vertices / vertices_edges / vertices_faces / edges_faces /
	// faces_edges / faces_faces are derived by rabbit-ear from our arrays)
	const cpFrame = ear.graph.flattenFrame(fold, 0);
	delete cpFrame.file_frames;
	const cp = ear.graph(structuredClone(cpFrame));
	const populatedErrors = ear.graph.validate(cp);

	const boundary = new Set(ear.graph.boundaryVertices(cp));
	const interior = cp.vertices_coords.map((_, v) => v).filter(v => !boundary.has(v));

	const kaw = ear.singleVertex.verticesFlatFoldabilityKawasaki(cp);
	const kawOk = ear.singleVertex.verticesFlatFoldableKawasaki(cp, KAWASAKI_TOL_RAD);
	const mae = ear.singleVertex.verticesFlatFoldabilityMaekawa(cp);
	const maeOk = ear.singleVertex.verticesFlatFoldableMaekawa(cp);
	const foldability = ear.singleVertex.verticesFoldability(cp);

	const crossings = ear.graph.intersectAllEdges(cp);
	const winding = ear.graph.makeFacesWinding(cp);

	const nFrames = ear.graph.countFrames(fold);
	const frames = [];
	for (let i = 1; i < nFrames; i += 1) frames.push(checkFrame(fold, cp, i));
	const f1 = frames.find(f => f.file_frames_index === 1);

	const out = {
		file: path,
		rabbit_ear_version: reVersion(),
		counts: {
			vertices: ear.graph.countVertices(fold),
			edges: ear.graph.countEdges(fold),
			faces: ear.graph.countFaces(fold),
			frames: nFrames, // rabbit-ear counts the top level as frame 0
			file_frames: (fold.file_frames || []).length,
			// 1 + the largest vertex index any *_vertices array references
			implied_vertices: ear.graph.countImpliedVertices(fold),
			boundary_vertices: boundary.size,
			interior_vertices: interior.length,
		},
		validate: {
			raw_errors: rawErrors,
			populated_errors: populatedErrors,
			faces_not_ccw: winding.map((ccw, f) => (ccw ? undefined : f)).filter(f => f !== undefined),
			edge_crossings: crossings.map(({ i, j, point }) => ({ edges: [i, j], point })),
		},
		kawasaki: {
			tolerance_rad: KAWASAKI_TOL_RAD,
			max_abs_rad: finiteMax(kaw),
			violations: kaw
				.map((d, v) => ({ vertex: v, value_rad: d, value_deg: d * R2D, interior: !boundary.has(v) }))
				.filter(({ vertex }) => !kawOk[vertex]),
		},
		maekawa: {
			violations: mae
				.map((d, v) => ({ vertex: v, deviation: d, interior: !boundary.has(v) }))
				.filter(({ vertex }) => !maeOk[vertex]),
		},
		foldability: {
			tolerance: FOLDABILITY_TOL,
			max: finiteMax(foldability),
			violations: foldability
				.map((d, v) => ({ vertex: v, value: d }))
				.filter(({ value }) => !(Math.abs(value) < FOLDABILITY_TOL)),
		},
		coord_tolerance_mm: COORD_TOL_MM,
		file_frame_1: f1 === undefined ? null : {
			title: f1.title,
			vertices: f1.vertices,
			coords_3d: f1.coords_3d,
			validate_errors: f1.validate_errors,
			rabbit_ear_fold_max_dev_mm: f1.rabbit_ear_fold_max_dev_mm,
		},
		frames,
	};
	process.stdout.write(`${JSON.stringify(out)}\n`);
};

if (process.argv.length !== 3) {
	process.stderr.write("usage: node check_fold.mjs FILE.fold\n");
	process.exit(2);
}
try {
	main(process.argv[2]);
} catch (error) {
	process.stderr.write(`check_fold: ${error && error.stack ? error.stack : error}\n`);
	process.exit(1);
}
