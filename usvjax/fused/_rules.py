"""Translation rules of the elementwise primitives: arithmetic, logic and bits, comparisons,
selects, conversions and the unary functions (see ``usvjax.fused._translate``)."""

from __future__ import annotations

import numpy as np

from ._scalars import MASKS, Base, Unsupported, Val, _kind, literal, wrap

_UNARY_F = {
    "sin": "math.sin({})",
    "cos": "math.cos({})",
    "tan": "math.tan({})",
    "asin": "math.asin({})",
    "acos": "math.acos({})",
    "atan": "math.atan({})",
    "sinh": "math.sinh({})",
    "cosh": "math.cosh({})",
    "tanh": "math.tanh({})",
    "asinh": "math.asinh({})",
    "acosh": "math.acosh({})",
    "atanh": "math.atanh({})",
    "exp": "math.exp({})",
    "exp2": "math.pow(2.0, {})",
    "log": "math.log({})",
    "log1p": "math.log1p({})",
    "expm1": "math.expm1({})",
    "sqrt": "_sqrt({})",
    "rsqrt": "(1.0 / _sqrt({}))",
    "cbrt": "np.cbrt({})",
    "floor": "np.floor({})",
    "ceil": "np.ceil({})",
    "erf": "math.erf({})",
    "erfc": "math.erfc({})",
    "logistic": "(1.0 / (1.0 + math.exp(-({}))))",
    "square": "(({0}) * ({0}))",
}
_POLY = ("sin", "cos")  # by the polynomial ``_psincos`` under ``fast_trig``


class Elementwise(Base):
    """Rules ``p_<primitive>(params, inputs, out_aval, uniform)`` of elementwise primitives."""

    def _sincos(self, ins, aval, u, which: int) -> Val:
        """sin (``which`` 0) or cos (1) of each component by ``_psincos``: one polynomial
        evaluation gives both, so sin and cos of the same value (the heading at every RK4
        stage) cost one (the pair is kept like any common subexpression)."""
        (x,) = ins
        comps = []
        for c in self._bcast(x, int(np.prod(aval.shape)) if aval.shape else 1):
            key = ("_psincos", c, u and self.hoist)
            pair = self.memo.get(key) if self.indent == 0 else None
            if pair is None:
                base = self.fresh()
                pair = (f"{base}_s", f"{base}_c")
                self.line(f"{pair[0]}, {pair[1]} = _psincos({c})", u)
                if self.indent == 0:
                    self.memo[key] = pair
            comps.append(pair[which])
        return Val(comps, tuple(aval.shape), np.dtype(aval.dtype), u)

    # ---------------------------------------------------------------------------- arithmetic
    def p_add(self, p, ins, aval, u):
        return self._elementwise("({} + {})", ins, aval, u, wrap_int=True)

    def p_add_any(self, p, ins, aval, u):  # the tangent sum of jvp (add_jaxvals)
        return self.p_add(p, ins, aval, u)

    def p_sub(self, p, ins, aval, u):
        return self._elementwise("({} - {})", ins, aval, u, wrap_int=True)

    def p_mul(self, p, ins, aval, u):
        if _kind(aval.dtype) == "b":
            return self._elementwise("({} & {})", ins, aval, u)
        return self._elementwise("({} * {})", ins, aval, u, wrap_int=True)

    def p_div(self, p, ins, aval, u):
        if _kind(aval.dtype) in "iu":
            return self._elementwise("_idiv({}, {})", ins, aval, u, wrap_int=True)
        return self._elementwise("({} / {})", ins, aval, u)

    def p_rem(self, p, ins, aval, u):
        if _kind(aval.dtype) in "iu":
            return self._elementwise("_irem({}, {})", ins, aval, u, wrap_int=True)
        return self._elementwise("math.fmod({}, {})", ins, aval, u)

    def p_pow(self, p, ins, aval, u):
        return self._elementwise("math.pow({}, {})", ins, aval, u)

    def p_atan2(self, p, ins, aval, u):
        return self._elementwise("_patan2({}, {})" if self.fast_trig else "math.atan2({}, {})", ins, aval, u)

    def p_max(self, p, ins, aval, u):
        if _kind(aval.dtype) == "f":
            return self._elementwise("_fmax({}, {})", ins, aval, u)
        return self._elementwise("max({}, {})", ins, aval, u)

    def p_min(self, p, ins, aval, u):
        if _kind(aval.dtype) == "f":
            return self._elementwise("_fmin({}, {})", ins, aval, u)
        return self._elementwise("min({}, {})", ins, aval, u)

    def p_neg(self, p, ins, aval, u):
        return self._elementwise("(-{})", ins, aval, u, wrap_int=True)

    def p_abs(self, p, ins, aval, u):
        if _kind(aval.dtype) == "f":
            return self._elementwise("abs({})", ins, aval, u)
        return self._elementwise("abs({})", ins, aval, u, wrap_int=True)

    def p_sign(self, p, ins, aval, u):
        if _kind(aval.dtype) == "f":
            return self._elementwise("_fsign({})", ins, aval, u)
        return self._elementwise("((1 if {0} > 0 else 0) - (1 if {0} < 0 else 0))", ins, aval, u)

    def p_round(self, p, ins, aval, u):
        method = int(p.get("rounding_method", 0))
        return self._elementwise("np.rint({})" if method == 1 else "_round_away({})", ins, aval, u)

    def p_integer_pow(self, p, ins, aval, u):
        y = int(p["y"])
        (x,) = ins
        exprs = []
        for c in x.comps:  # jax._src.lax.lax._integer_pow: square and multiply
            if y == 0:
                exprs.append(literal(1, aval.dtype))
                continue
            yy, base, acc = abs(y), c, None
            steps = []
            while yy > 0:
                if yy & 1:
                    acc = base if acc is None else f"({acc} * {base})"
                yy >>= 1
                if yy > 0:
                    nm = self.fresh() + "_p"
                    steps.append((nm, f"({base} * {base})"))
                    base = nm
            for nm, e in steps:
                self.line(f"{nm} = {e}", u)
            e = f"(1.0 / {acc})" if y < 0 else str(acc)
            if _kind(aval.dtype) in "iu":
                e = wrap(e, aval.dtype)
            exprs.append(e)
        return self.assign(exprs, aval.shape, aval.dtype, u)

    def p_clamp(self, p, ins, aval, u):
        lo, x, hi = ins
        if _kind(aval.dtype) == "f":
            return self._elementwise("_fmin(_fmax({1}, {0}), {2})", [lo, x, hi], aval, u)
        return self._elementwise("min(max({1}, {0}), {2})", [lo, x, hi], aval, u)

    def p_nextafter(self, p, ins, aval, u):
        return self._elementwise("np.nextafter({}, {})", ins, aval, u)

    # ---------------------------------------------------------------------------- logic, bits
    def p_and(self, p, ins, aval, u):
        return self._elementwise("({} & {})", ins, aval, u)

    def p_or(self, p, ins, aval, u):
        return self._elementwise("({} | {})", ins, aval, u)

    def p_xor(self, p, ins, aval, u):
        return self._elementwise("({} ^ {})", ins, aval, u)

    def p_not(self, p, ins, aval, u):
        if _kind(aval.dtype) == "b":
            return self._elementwise("(not {})", ins, aval, u)
        return self._elementwise("(~{})", ins, aval, u, wrap_int=True)

    def p_shift_left(self, p, ins, aval, u):
        bits = np.dtype(aval.dtype).itemsize * 8
        return self._elementwise(f"(({{0}} << {{1}}) if {{1}} < {bits} else 0)", ins, aval, u, wrap_int=True)

    def p_shift_right_logical(self, p, ins, aval, u):
        d = np.dtype(aval.dtype)
        bits = d.itemsize * 8
        if bits == 64:
            return self._elementwise("_srl64({}, {})", ins, aval, u)
        m = MASKS[bits]
        return self._elementwise(f"((({{0}} & {m}) >> {{1}}) if {{1}} < {bits} else 0)", ins, aval, u, wrap_int=True)

    def p_shift_right_arithmetic(self, p, ins, aval, u):
        bits = np.dtype(aval.dtype).itemsize * 8
        if _kind(aval.dtype) == "u":
            m = MASKS.get(bits)
            if m is None:
                raise Unsupported("shift_right_arithmetic of uint64")
            half = 1 << (bits - 1)
            signed = f"(((({{0}}) + {half}) & {m}) - {half})"
            return self._elementwise(f"(({signed} >> min({{1}}, {bits - 1})))", ins, aval, u, wrap_int=True)
        return self._elementwise(f"({{0}} >> min({{1}}, {bits - 1}))", ins, aval, u, wrap_int=True)

    def _compare(self, op, ins, aval, u):
        for v in ins:
            if np.dtype(v.dtype) == np.uint64:
                raise Unsupported("comparison of uint64")
        return self._elementwise(f"({{}} {op} {{}})", ins, aval, u)

    def p_is_finite(self, p, ins, aval, u):
        return self._elementwise("((({0}) - ({0})) == 0.0)", ins, aval, u)

    def p_lt(self, p, ins, aval, u):
        return self._compare("<", ins, aval, u)

    def p_le(self, p, ins, aval, u):
        return self._compare("<=", ins, aval, u)

    def p_gt(self, p, ins, aval, u):
        return self._compare(">", ins, aval, u)

    def p_ge(self, p, ins, aval, u):
        return self._compare(">=", ins, aval, u)

    def p_eq(self, p, ins, aval, u):
        return self._compare("==", ins, aval, u)

    def p_ne(self, p, ins, aval, u):
        return self._compare("!=", ins, aval, u)

    def p_select_n(self, p, ins, aval, u):
        which, *cases = ins
        n = int(np.prod(aval.shape)) if aval.shape else 1
        w = self._bcast(which, n)
        cs = [self._bcast(c, n) for c in cases]
        exprs = []
        for i in range(n):
            if len(cases) == 1:
                exprs.append(cs[0][i])
            elif _kind(which.dtype) == "b" and len(cases) == 2:
                exprs.append(f"({cs[1][i]} if {w[i]} else {cs[0][i]})")
            else:
                e = cs[-1][i]
                for j in range(len(cases) - 2, -1, -1):
                    e = f"({cs[j][i]} if {w[i]} == {j} else {e})"
                exprs.append(e)
        return self.assign(exprs, aval.shape, aval.dtype, u)

    # ---------------------------------------------------------------------------- conversions
    def p_convert_element_type(self, p, ins, aval, u):
        (x,) = ins
        src, dst = _kind(x.dtype), _kind(aval.dtype)
        if src == dst and np.dtype(x.dtype) == np.dtype(aval.dtype):
            return Val(x.comps, x.shape, x.dtype, x.uniform)
        if dst == "f":
            if src == "b":
                fmt = "(1.0 if {} else 0.0)"
            elif np.dtype(x.dtype) == np.uint64:
                fmt = "_u64_to_f({})"
            else:
                fmt = "float({})"
        elif dst == "b":
            fmt = "({} != 0)"
        elif src == "f":
            info = np.iinfo(aval.dtype)
            fmt = f"_f2i({{}}, {int(info.min)}, {int(info.max) if info.max < 2**63 else 2**63 - 1})"
        elif src == "b":
            fmt = "(1 if {} else 0)"
        else:
            return self._elementwise("{}", ins, aval, u, wrap_int=True)
        return self._elementwise(fmt, ins, aval, u)

    def p_bitcast_convert_type(self, p, ins, aval, u):
        (x,) = ins
        src, dst = np.dtype(x.dtype), np.dtype(aval.dtype)
        if src.itemsize != dst.itemsize or src.itemsize != 8:
            raise Unsupported(f"bitcast_convert_type {src} -> {dst}")
        if _kind(dst) == "f" and _kind(src) in "iu":
            return self._elementwise("_i64_as_f64({})", ins, aval, u)
        if _kind(src) == "f" and _kind(dst) in "iu":
            return self._elementwise("_f64_as_i64({})", ins, aval, u)
        return Val(x.comps, x.shape, dst, x.uniform)


def _add_unary(name: str, fmt: str) -> None:
    def rule(self, p, ins, aval, u, _fmt=fmt, _name=name):
        if _kind(aval.dtype) != "f":
            raise Unsupported(f"{_name} of {aval.dtype}")
        if self.fast_trig and _name in _POLY:
            return self._sincos(ins, aval, u, 0 if _name == "sin" else 1)
        if self.fast_trig and _name == "log":  # the polynomial of ``_log``: no libm call in the lane loop
            return self._elementwise("_plog({})", ins, aval, u)
        return self._elementwise(_fmt, ins, aval, u)

    setattr(Elementwise, f"p_{name}", rule)


for _n, _f in _UNARY_F.items():
    _add_unary(_n, _f)
