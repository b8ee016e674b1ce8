#!/usr/bin/env python3
"""Generates the EKF's transition matrix (fsw/src/fsw_ekf_jac_gen.c) and proves it against a sympy model.

    python fsw/ekf/gen.py --write   # rewrite fsw/src/fsw_ekf_jac_gen.c
    python fsw/ekf/gen.py --check   # exit 1 if the file differs from what it would write, or if the
                                    # emitted expressions are not the model's transition matrix

The model (docs/fsw-ekf.md, "Dynamics"): error state x = (dtheta, d omega, d b, d p1, d p2), 15 states;
    dtheta'  = -[w x] dtheta + d omega
    d omega' = J^-1 (3 n^2 c x J c - omega x J omega) + 1e-6 J^-1 (m x B + tau(p1) + tau(p2))
with c = (I - [dtheta x]) A e3, omega = w + d omega, B = B_body - d b (the control field comes from the
bias-corrected measurement, so at the start of a sub-step it has no first-order attitude error) and the
disturbance torques of fsw_ekf_dist_t: CONST tau = p, DIPOLE tau = 1e-3 p x B (mA m^2, uT -> uN m, and the
state's dipole is part of m), AERO tau = x_flow x p with x_flow = (I - [dtheta x]) A e1. F = df/dx at
x = 0 (sympy.jacobian). The transition over a sub-step h is
    Phi = I + F h + (F^2 + G) h^2 / 2,
the second-order Taylor term of a time-varying F: G = dF/dt for the vectors the filter holds fixed in
orbital axes, which turn at -Omega in body axes (Omega = w - omega0 A e2): the control field's bias error
(G_wb), the dipole model's field and the aerodynamic model's flow axis (G_wp), and the body-axes control
field turned by the attitude error that the rate error builds up within the step
(G_ww = 1e-6 J^-1 [m x][B x]). The slower turns (gravity gradient axis, omega itself) are left out.

The emitted C follows the block recipe of the flight code (Ftt, Fww, Fwb, Fwt, Fwp, then the products),
term by term and in its evaluation order, so the generated code rounds as the hand-written code did;
what is known to be zero (skew diagonals, the identity's off-diagonal, products of them) is left out,
which is where the generated code is cheaper. Every emitted entry of the first 6 rows of Phi is
checked to equal the model's, symbolically, for every pair of disturbance models: --check fails if
one does not (e.g. a sign flipped in the recipe).
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

import sympy as sp

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "fsw"))
from gen_sync import check_mode, sync  # noqa: E402  (fsw/gen_sync.py: run as a script, not a package)

OUT_C = ROOT / "fsw" / "src" / "fsw_ekf_jac_gen.c"
N = 15
IA, IW, IB, IT, IX2 = 0, 3, 6, 9, 12
COLS = {IA: "IA", IW: "IW", IB: "IB"}
MODELS = ("CONST", "DIPOLE", "AERO", "NONE")


# ----------------------------------------------------------------------------------------------------
# Expressions in evaluation order: each node is one C operation (or a leaf); the tree fixes the
# association of sums and products, which is what decides the rounding. Exact zeros and ones are
# folded away (x + 0, x * 1, x * 0), the only rewrites that keep every rounding as it was.

class E:
    __slots__ = ("op", "args", "text", "sym")

    def __init__(self, op: str, args: tuple = (), text: str = "", sym: sp.Expr | None = None) -> None:
        self.op, self.args, self.text, self.sym = op, args, text, sym


ZERO = E("num", text="FSW_C(0.0)", sym=sp.Integer(0))
ONE = E("num", text="FSW_C(1.0)", sym=sp.Integer(1))


def leaf(text: str, sym: sp.Expr) -> E:
    return E("leaf", text=text, sym=sym)


def add(a: E, b: E) -> E:
    if b is ZERO:
        return a
    if a is ZERO:
        return b
    return E("+", (a, b))


def sub(a: E, b: E) -> E:
    if b is ZERO:
        return a
    if a is ZERO:
        return neg(b)
    return E("-", (a, b))


def mul(a: E, b: E) -> E:
    if a is ZERO or b is ZERO:
        return ZERO
    if a is ONE:
        return b
    if b is ONE:
        return a
    return E("*", (a, b))


def neg(a: E) -> E:
    if a is ZERO:
        return ZERO
    if a.op == "neg":
        return a.args[0]
    return E("neg", (a,))


def dot3(a: list[E], b: list[E]) -> E:
    """a0 b0 + a1 b1 + a2 b2, summed left to right."""
    return add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))


def to_sym(e: E, memo: dict[int, sp.Expr]) -> sp.Expr:
    if e.sym is not None:
        return e.sym
    k = id(e)
    if k not in memo:
        a = [to_sym(x, memo) for x in e.args]
        memo[k] = {"+": lambda: a[0] + a[1], "-": lambda: a[0] - a[1], "*": lambda: a[0] * a[1],
                   "neg": lambda: -a[0], "var": lambda: a[0]}[e.op]()
    return memo[k]


def c_expr(e: E, top: bool = True) -> str:
    if e.op in ("leaf", "num", "var"):
        return e.text
    if e.op == "neg":
        inner = c_expr(e.args[0], False)
        s = "-" + (inner if e.args[0].op in ("leaf", "num", "var") else "(" + inner + ")")
        return s if top else "(" + s + ")"
    a, b = e.args
    sa, sb = c_expr(a, False), c_expr(b, False)
    if e.op == "*":
        # left-nested products and every sum inside a product are parenthesised explicitly
        sa = "(" + sa + ")" if a.op in ("+", "-", "*") else sa
        sb = "(" + sb + ")" if b.op in ("+", "-", "*") else sb
        s = f"{sa} * {sb}"
    else:
        sa = "(" + sa + ")" if a.op in ("+", "-") else sa
        sb = "(" + sb + ")" if b.op in ("+", "-") else sb
        s = f"{sa} {e.op} {sb}"
    return s


def mat(f) -> list[list[E]]:
    return [[f(i, j) for j in range(3)] for i in range(3)]


def skew(v: list[E]) -> list[list[E]]:
    """[v x] as fsw_skew builds it."""
    return [[ZERO, neg(v[2]), v[1]], [v[2], ZERO, neg(v[0])], [neg(v[1]), v[0], ZERO]]


def m3_mul(a: list[list[E]], b: list[list[E]]) -> list[list[E]]:
    return mat(lambda i, j: add(add(mul(a[i][0], b[0][j]), mul(a[i][1], b[1][j])), mul(a[i][2], b[2][j])))


def cross_cross(a: list[E], b: list[E]) -> list[list[E]]:
    """[a x][b x] = b a^T - (a . b) I."""
    d = dot3(a, b)
    return mat(lambda i, j: sub(mul(b[i], a[j]), d if i == j else ZERO))


def cross(a: list[E], b: list[E]) -> list[E]:
    return [sub(mul(a[1], b[2]), mul(a[2], b[1])), sub(mul(a[2], b[0]), mul(a[0], b[2])),
            sub(mul(a[0], b[1]), mul(a[1], b[0]))]


def ident(i: int, j: int) -> E:
    return ONE if i == j else ZERO


# ----------------------------------------------------------------------------------------------------
# Symbols: the sympy value of every leaf the C code reads.

def vec_syms(name: str) -> list[sp.Symbol]:
    return list(sp.symbols(f"{name}0:3", real=True))


S_W, S_J, S_C, S_X, S_Y = vec_syms("w"), vec_syms("J"), vec_syms("c"), vec_syms("x"), vec_syms("y")
S_M, S_BB, S_PA = vec_syms("m"), vec_syms("bb"), vec_syms("pa")
S_N2, S_O0, S_H, S_MU, S_KD = sp.symbols("n2 omega0 h mu kd", real=True)
S_OM = [S_W[i] - S_O0 * S_Y[i] for i in range(3)]


class Leaves:
    """The C names of the model's inputs (ekf_model_t md, the DCM A, the rate w, ...)."""

    def __init__(self, aero: bool) -> None:
        v = lambda fmt, syms: [leaf(fmt % i, syms[i]) for i in range(3)]  # noqa: E731
        self.w = v("w->v[%d]", S_W)
        self.J = v("md->J.v[%d]", S_J)
        self.Ji = v("md->Jinv.v[%d]", [1 / s for s in S_J])
        self.Jiu = v("md->Jinv_u.v[%d]", [S_MU / s for s in S_J])
        self.c = v("A->m[%d][2]", S_C)
        self.xf = v("A->m[%d][0]", S_X)
        self.m = v("md->m_Am2.v[%d]", S_M)
        self.pa = v("md->aero_uNm.v[%d]", S_PA if aero else [sp.Integer(0)] * 3)
        self.bb = v("bb->v[%d]", S_BB)
        self.om = v("om->v[%d]", S_OM)
        self.n2 = leaf("md->n2", S_N2)
        self.h = leaf("h", S_H)
        self.hh = leaf("hh", S_H ** 2 / 2)
        self.kd = leaf("UNM_PER_MAM2_UT", S_KD)
        self.three = E("num", text="FSW_C(3.0)", sym=sp.Integer(3))


# ----------------------------------------------------------------------------------------------------
# C functions: statements are stores (target = expression) and locals; a local is declared only if a
# store uses it, and a function takes only the parameters it reads.

class Fn:
    def __init__(self, name: str, params: list[tuple[str, str]], doc: str) -> None:
        self.name, self.params, self.doc = name, params, doc
        self.stmts: list[tuple[str, str, E]] = []  # (kind: local | store | open | close, target, expr)
        self.nlocal = 0
        self.used_params: list[str] = []

    def local(self, e: E, stem: str) -> E:
        if e.op in ("leaf", "num", "var") or (e.op == "neg" and e.args[0].op in ("leaf", "num", "var")):
            return e
        self.nlocal += 1
        v = E("var", (e,), text=f"{stem}{self.nlocal}")
        self.stmts.append(("local", v.text, e))
        return v

    def store(self, target: str, e: E, memo: dict[int, sp.Expr]) -> E:
        self.stmts.append(("store", target, e))
        return leaf(target, to_sym(e, memo))

    def render(self) -> str:
        used: set[str] = set()

        def walk(e: E) -> None:
            if e.op == "var":
                if e.text not in used:
                    used.add(e.text)
                    walk(e.args[0])
                return
            for a in e.args:
                walk(a)
        for kind, _, e in self.stmts:
            if kind == "store":
                walk(e)
        body, depth = [], 1
        for kind, target, e in self.stmts:
            pad = "    " * depth
            if kind == "local":
                if target in used:
                    body.append(wrap(f"{pad}const fsw_real_t {target} = {c_expr(e)};", pad))
            elif kind == "store":
                body.append(wrap(f"{pad}{target} = {c_expr(e)};", pad))
            elif kind == "open":
                body.append(f"{pad}{target}")
                depth += 1
            else:
                depth -= 1
                body.append("    " * depth + target)
        text = "\n".join(body)
        self.used_params = [n for _, n in self.params if uses(text, n)]
        params = [d for d, n in self.params if n in self.used_params]
        head = f"static void {self.name}("
        sig, line = "", head
        for k, d in enumerate(params):
            piece = d + (", " if k + 1 < len(params) else ")")
            if len(line) + len(piece.rstrip()) > 116:
                sig += line.rstrip() + "\n"
                line = " " * len(head)
            line += piece
        sig += line
        return f"/* {self.doc} */\n{sig}\n{{\n{text}\n}}\n"


def wrap(line: str, pad: str, width: int = 116) -> str:
    """Breaks a long statement before a binary operator; continuation lines are indented once more."""
    out = []
    while len(line) > width:
        cut = max(line.rfind(op, len(pad) + 8, width) for op in (" + ", " - ", " * "))
        if cut < 0:
            break
        out.append(line[:cut])
        line = pad + "        " + line[cut + 1:]
    return "\n".join(out + [line])


def uses(text: str, name: str) -> bool:
    return re.search(r"(?<![\w>.])" + re.escape(name) + r"\b", text) is not None


PARAMS = [("const ekf_model_t *md", "md"), ("const fsw_mat3_t *A", "A"), ("const fsw_vec3_t *w", "w"),
          ("const fsw_vec3_t *bb", "bb"), ("const fsw_vec3_t *om", "om"), ("fsw_real_t h", "h"),
          ("fsw_real_t hh", "hh"), ("int ix", "ix")]
P_F_IN, P_F_OUT = ("const ekf_jac_t *F", "F"), ("ekf_jac_t *F", "F")
P_D, P_FWP, P_AERO = ("fsw_real_t D[6][FSW_EKF_N]", "D"), ("fsw_mat3_t *Fwp", "Fwp"), ("bool aero", "aero")


def mat_leaves(prefix: str, m: list[list[E]], fn: Fn, memo: dict[int, sp.Expr]) -> list[list[E]]:
    """Stores the non-zero entries of m in prefix.m[i][j]; the zeros stay known zeros."""
    return mat(lambda i, j: ZERO if m[i][j] is ZERO else fn.store(f"{prefix}.m[{i}][{j}]", m[i][j], memo))


# ----------------------------------------------------------------------------------------------------
# The recipe: the blocks of F and the rows of Phi, in the flight code's order.

class Recipe:
    def __init__(self, models: tuple[str, str]) -> None:
        self.models = models
        self.aero = "AERO" in models
        self.L = Leaves(self.aero)
        self.memo: dict[int, sp.Expr] = {}
        self.fns: list[Fn] = []
        self.D: dict[tuple[int, int], E] = {}
        self.dist_fns: dict[str, Fn] = {}

    def fn(self, name: str, extra: list[tuple[str, str]], doc: str) -> Fn:
        f = Fn(name, PARAMS + extra, doc)
        self.fns.append(f)
        return f

    def build(self) -> None:
        L, memo = self.L, self.memo
        w = L.w
        ftt = [[ZERO, w[2], neg(w[1])], [neg(w[2]), ZERO, w[0]], [w[1], neg(w[0]), ZERO]]
        # -- Jacobian blocks
        f = self.fn("jac_core", [P_AERO, P_F_OUT],
                    "Fww = J^-1 ([J w x] - [w x] J), Fwb = -J^-1 [m x], Fwt = J^-1 3 n^2 ([c x] J - [J c x]) [c x]"
                    "\n * - J^-1 [p_aero x][x_flow x] (with an aerodynamic state)")
        jw = [mul(L.J[i], w[i]) for i in range(3)]
        jc = [mul(L.J[i], L.c[i]) for i in range(3)]
        t1 = skew(jw)
        fww = mat(lambda i, j: mul(L.Ji[i], add(t1[i][j], mul(ftt[i][j], L.J[j]))))
        fww = mat_leaves("F->Fww", fww, f, memo)
        t1 = skew(L.m)
        fwb = mat_leaves("F->Fwb", mat(lambda i, j: mul(neg(L.Jiu[i]), t1[i][j])), f, memo)
        t1, t2 = skew(L.c), skew(jc)
        t2 = mat(lambda i, j: sub(mul(t1[i][j], L.J[j]), t2[i][j]))
        t2 = mat(lambda i, j: f.local(t2[i][j], "g"))
        gg = m3_mul(t2, t1)
        k3 = f.local(mul(L.three, L.n2), "k")
        g = [f.local(mul(k3, L.Ji[i]), "k") for i in range(3)]
        fwt = mat(lambda i, j: mul(gg[i][j], g[i]))
        fwt_grav = mat_leaves("F->Fwt", fwt, f, memo)
        cc = cross_cross(L.pa, L.xf)
        fwt_aero = mat(lambda i, j: sub(fwt_grav[i][j], mul(L.Jiu[i], cc[i][j])))
        f.stmts.append(("open", "if (aero) {", ZERO))
        d = f.local(dot3(L.pa, L.xf), "d")
        cc = mat(lambda i, j: sub(mul(L.xf[i], L.pa[j]), d if i == j else ZERO))
        for i in range(3):
            for j in range(3):
                f.stmts.append(("store", f"F->Fwt.m[{i}][{j}]",
                                sub(leaf(f"F->Fwt.m[{i}][{j}]", sp.Integer(0)), mul(L.Jiu[i], cc[i][j]))))
        f.stmts.append(("close", "}", ZERO))
        fwt = mat(lambda i, j: leaf(f"F->Fwt.m[{i}][{j}]",
                                    to_sym(fwt_aero[i][j] if self.aero else fwt_grav[i][j], memo)))
        self.ftt, self.fww, self.fwb, self.fwt = ftt, fww, fwb, fwt
        self.rows(f)

    def put(self, f: Fn, r: int, col: int, e: E) -> None:
        base = max(c for c in (IA, IW, IB, IT, IX2) if c <= col)
        name = COLS.get(base, "ix")
        self.D[(r, col)] = e
        f.store(f"D[{r}][{name} + {col - base}]" if name != "ix" else f"D[{r}][ix + {col - base}]", e, self.memo)

    def rows(self, _f: Fn) -> None:
        L = self.L
        ftt, fww, fwb, fwt = self.ftt, self.fww, self.fwb, self.fwt
        w, h, hh = L.w, L.h, L.hh
        f = self.fn("rows_att", [P_F_IN, P_D],
                    "Attitude rows: I + h Ftt + h^2/2 (Ftt^2 + Fwt), h I + h^2/2 (Ftt + Fww), h^2/2 Fwb;"
                    "\n * Ftt^2 = [w x]^2 = w w^T - |w|^2 I")
        w2 = f.local(dot3(w, w), "s")
        for i in range(3):
            for j in range(3):
                f2 = sub(mul(w[i], w[j]), mul(ident(i, j), w2))
                self.put(f, i, IA + j, add(add(ident(i, j), mul(h, ftt[i][j])), mul(hh, add(f2, fwt[i][j]))))
                self.put(f, i, IW + j, add(mul(h, ident(i, j)), mul(hh, add(ftt[i][j], fww[i][j]))))
                self.put(f, i, IB + j, mul(hh, fwb[i][j]))
        f = self.fn("rows_rate_att", [P_F_IN, P_D],
                    "Rate rows, attitude columns: h Fwt + h^2/2 (Fwt Ftt + Fww Fwt)")
        t1 = m3_mul(fwt, ftt)
        t2 = m3_mul(fww, fwt)
        for i in range(3):
            for j in range(3):
                self.put(f, 3 + i, IA + j, add(mul(h, fwt[i][j]), mul(hh, add(t1[i][j], t2[i][j]))))
        f = self.fn("rows_rate_rest", [P_F_IN, P_D],
                    "Rate rows, rate and bias columns: I + h Fww + h^2/2 (Fwt + Fww^2 + J^-1 [m x][B x]),"
                    "\n * h Fwb + h^2/2 (Fww Fwb + J^-1 [m x][Omega x])")
        t1 = m3_mul(fww, fww)
        t2 = cross_cross(L.m, L.bb)
        t1 = mat(lambda i, j: add(t1[i][j], mul(L.Jiu[i], t2[i][j])))
        t3 = cross_cross(L.m, L.om)
        t2 = m3_mul(fww, fwb)
        t2 = mat(lambda i, j: add(t2[i][j], mul(L.Jiu[i], t3[i][j])))
        for i in range(3):
            for j in range(3):
                self.put(f, 3 + i, IW + j, add(add(ident(i, j), mul(h, fww[i][j])), mul(hh, add(fwt[i][j], t1[i][j]))))
                self.put(f, 3 + i, IB + j, add(mul(h, fwb[i][j]), mul(hh, t2[i][j])))
        for k, ix in ((0, IT), (1, IX2)):
            self.dist(self.models[k], ix)

    def dist(self, model: str, ix: int) -> None:
        """The disturbance columns of one state, and its Fwp for the process noise."""
        L, memo = self.L, self.memo
        h, hh, fww = L.h, L.hh, self.fww
        extra = [P_F_IN, P_D, P_FWP]
        docs = {"CONST": "tau = p: Fwp = J^-1 (diagonal); h^2/2 Fwp and h Fwp + h^2/2 Fww Fwp",
                "DIPOLE": "tau = p x B / 1000: Fwp = -J^-1 [B x] / 1000, Fwp' = -J^-1 [(B x Omega) x] / 1000;"
                          "\n * h^2/2 Fwp and h Fwp + h^2/2 (Fww Fwp + Fwp')",
                "AERO": "tau = x_flow x p: Fwp = J^-1 [x_flow x], Fwp' = J^-1 [(x_flow x Omega) x];"
                        "\n * h^2/2 Fwp and h Fwp + h^2/2 (Fww Fwp + Fwp')",
                "NONE": "no disturbance: zero columns"}
        f = Fn(f"dist_{model.lower()}", PARAMS + extra, docs[model])
        first = model not in self.dist_fns
        if model == "CONST":
            fwp = mat(lambda i, j: L.Jiu[i] if i == j else ZERO)
            for i in range(3):
                for j in range(3):
                    self.put(f, i, ix + j, mul(mul(hh, ident(i, j)), L.Jiu[i]))
                    self.put(f, 3 + i, ix + j, mul(add(mul(h, ident(i, j)), mul(hh, fww[i][j])), L.Jiu[j]))
        elif model == "NONE":
            fwp = mat(lambda i, j: ZERO)
            for i in range(3):
                for j in range(3):
                    self.put(f, i, ix + j, ZERO)
                    self.put(f, 3 + i, ix + j, ZERO)
        else:
            u, gk = (L.bb, neg(L.kd)) if model == "DIPOLE" else (L.xf, ONE)
            ud = [f.local(e, "u") for e in cross(u, L.om)]
            gi = [f.local(mul(gk, L.Jiu[i]), "k") for i in range(3)]
            sk, skd = skew(u), skew(ud)
            fwp = mat(lambda i, j: mul(gi[i], sk[i][j]))
            fwp = mat(lambda i, j: ZERO if fwp[i][j] is ZERO else f.local(fwp[i][j], "p"))
            fwpd = mat(lambda i, j: mul(gi[i], skd[i][j]))
            t1 = m3_mul(fww, fwp)
            for i in range(3):
                for j in range(3):
                    self.put(f, i, ix + j, mul(hh, fwp[i][j]))
                    self.put(f, 3 + i, ix + j, add(mul(h, fwp[i][j]), mul(hh, add(t1[i][j], fwpd[i][j]))))
        for i in range(3):
            for j in range(3):
                f.store(f"Fwp->m[{i}][{j}]", fwp[i][j], memo)
        if first:
            self.dist_fns[model] = f


# ----------------------------------------------------------------------------------------------------
# The model, independently: F = df/dx, G, Phi.

def model_phi(models: tuple[str, str]) -> sp.Matrix:
    th, dw, db = sp.Matrix(vec_syms("th")), sp.Matrix(vec_syms("dw")), sp.Matrix(vec_syms("db"))
    p = [sp.Matrix(vec_syms("pA")), sp.Matrix(vec_syms("pB"))]
    x = sp.Matrix.vstack(th, dw, db, p[0], p[1])
    W, C, X, Y = (sp.Matrix(v) for v in (S_W, S_C, S_X, S_Y))
    M, BB = sp.Matrix(S_M), sp.Matrix(S_BB)
    PA = sp.Matrix(S_PA) if "AERO" in models else sp.zeros(3, 1)
    Jm = sp.diag(*S_J)
    Om = sp.Matrix(S_OM)

    def sk(v: sp.Matrix) -> sp.Matrix:
        return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    ct = C + C.cross(th)
    wt = W + dw
    tau_si = 3 * S_N2 * ct.cross(Jm * ct) - wt.cross(Jm * wt)
    xft = X + X.cross(th)
    mt = M
    tau_u = sp.zeros(3, 1)
    paero = PA
    for k in range(2):
        if models[k] == "CONST":
            tau_u += p[k]
        elif models[k] == "DIPOLE":
            mt = mt + S_KD * p[k]
        elif models[k] == "AERO":
            paero = paero + p[k]
    tau_u += mt.cross(BB - db) + (xft.cross(paero) if "AERO" in models else sp.zeros(3, 1))
    wdot = Jm.inv() * tau_si + S_MU * Jm.inv() * tau_u
    thdot = -W.cross(th) + dw
    f = sp.Matrix.vstack(thdot, wdot, sp.zeros(9, 1))
    zero = {s: 0 for s in x}
    F = f.jacobian(x).subs(zero)
    G = sp.zeros(N, N)
    # the rate error turns the body-axes control field: torque J^-1 [m x][B x] (dtheta - dtheta0)
    K = (S_MU * Jm.inv() * M.cross(BB + BB.cross(th))).jacobian(th)
    G[IW:IW + 3, IW:IW + 3] = K
    # the bias error, frozen in orbital axes, turns at -Omega: e' = -[Omega x] e
    G[IW:IW + 3, IB:IB + 3] = F[IW:IW + 3, IB:IB + 3] * (-sk(Om))
    # Fwp of the dipole and aerodynamic models turns with its vector u (B or x_flow): u' = u x Omega
    for k, ix in ((0, IT), (1, IX2)):
        if models[k] in ("DIPOLE", "AERO"):
            U = BB if models[k] == "DIPOLE" else X
            Fp = F[IW:IW + 3, ix:ix + 3]
            ud = U.cross(Om)
            G[IW:IW + 3, ix:ix + 3] = sum((Fp.diff(U[i]) * ud[i] for i in range(3)), sp.zeros(3, 3))
    phi = sp.eye(N) + F * S_H + (F * F + G) * S_H ** 2 / 2
    return phi[:6, :]


def verify(models: tuple[str, str]) -> list[str]:
    r = Recipe(models)
    r.build()
    phi = model_phi(models)
    bad = []
    for row in range(6):
        for col in range(N):
            e = r.D.get((row, col))
            got = sp.Integer(0) if e is None else to_sym(e, r.memo)
            if sp.expand(got - phi[row, col]) != 0:
                bad.append(f"models {models}: Phi[{row}][{col}] of the generated code differs from the model")
    return bad


# ----------------------------------------------------------------------------------------------------
# The file.

HEAD = """/* GENERATED by fsw/ekf/gen.py (sympy {ver}): do not edit by hand (make ekf-gen).
 * The first 6 rows of the EKF's transition matrix Phi = I + F h + (F^2 + G) h^2 / 2 over one sub-step
 * (fsw/ekf/gen.py has the model; docs/fsw-ekf.md, "Dynamics"), block by block in the order the
 * hand-written code evaluated them; entries that are structurally zero are not computed. Every entry
 * is checked against sympy's derivation of the model (make test-ekf-gen). */
#include "fsw_ekf_internal.h"

/* The non-zero entries of the blocks of F (the zeros are never read). */
typedef struct {{
    fsw_mat3_t Fww, Fwb, Fwt;
}} ekf_jac_t;
"""

ENTRY = """/* D = rows 0..5 of Phi (the bias and disturbance rows are the identity), and Fwp of each disturbance
 * state for the process noise. */
void fsw_ekf_transition(const ekf_model_t *md, const fsw_mat3_t *A, const fsw_vec3_t *w, fsw_real_t h,
                        fsw_real_t D[6][FSW_EKF_N], fsw_mat3_t Fwp[2])
{{
    const fsw_real_t hh = FSW_C(0.5) * h * h;
    const bool aero = md->dist[0] == (uint8_t)FSW_EKF_DIST_AERO || md->dist[1] == (uint8_t)FSW_EKF_DIST_AERO;
    const fsw_vec3_t bb = fsw_mat3_mul_vec(A, &md->b_orb_uT);
    fsw_vec3_t om;
    ekf_jac_t F;
    int i, k;
    for (i = 0; i < 3; ++i) {{
        om.v[i] = w->v[i] - md->omega0 * A->m[i][1];
    }}
{calls}
    for (k = 0; k < 2; ++k) {{
        const int ix = (k == 0) ? IT : IX2;
        switch (md->dist[k]) {{
{cases}
        }}
    }}
}}
"""


def call(f: Fn, extra: dict[str, str] | None = None) -> str:
    m = {"bb": "&bb", "om": "&om", "F": "&F", "Fwp": "&Fwp[k]"}
    m.update(extra or {})
    return f"{f.name}({', '.join(m.get(p, p) for p in f.used_params)});"


def generate() -> str:
    r = Recipe(("AERO", "DIPOLE"))  # the aerodynamic branch of jac_core is emitted; the text is the same for all
    r.build()
    for m in ("CONST", "NONE"):
        r.dist(m, IT)
    parts = [HEAD.format(ver=sp.__version__)]
    for f in r.fns:
        parts.append(f.render())
    for m in MODELS:
        parts.append(r.dist_fns[m].render())
    calls = "\n".join("    " + call(f) for f in r.fns)
    cases = []
    for m in MODELS:
        label = "default:" if m == "NONE" else f"case (uint8_t)FSW_EKF_DIST_{m}:"
        cases.append(f"        {label}\n            {call(r.dist_fns[m])}\n            break;")
    parts.append(ENTRY.format(calls=calls, cases="\n".join(cases)))
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    check = check_mode(argv, __doc__)
    bad = []
    for a in ("CONST", "DIPOLE", "AERO"):
        for b in MODELS:
            bad += verify((a, b))
    for line in bad:
        print(f"gen.py: {line}", file=sys.stderr)
    if bad:
        return 1
    return sync({OUT_C: generate()}, ROOT, check, "fsw/ekf/gen.py", "its sympy model", "ekf-gen")


if __name__ == "__main__":
    sys.exit(main())
