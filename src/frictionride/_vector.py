"""Explicit vector arithmetic for the kernels: four or eight lanes at once, in the order written.

numba leaves LLVM's SLP vectoriser off, and LLVM's loop vectoriser does not take the vehicle
kernel's loops across its few lanes (a trip count known only at run time, and short), so
those sums ran one lane at a time. The intrinsics here emit LLVM's vector instructions
themselves, ``<4 x double>``: each is the IEEE operation of every lane, with no fast-math
flag, so each lane gets the bits of the same sum written for one lane, on any CPU (a CPU
with narrower vectors takes a vector in pieces, with the same results). They read and
write through the arrays' data pointers without bounds checks, as the kernels' loops do
with numba's defaults: the caller keeps the four lanes inside the arrays.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic

#: The lanes one vector holds.
WIDTH = 4


def _c_array(ty, ndim, name, dtype=types.float64):
    if not (
        isinstance(ty, types.Array) and ty.dtype == dtype and ty.ndim == ndim and ty.layout == "C"
    ):
        raise TypingError(f"{name}: a C-contiguous {ndim}-d {dtype} array, not {ty}")


def _vector_type(width=WIDTH):
    return ir.VectorType(ir.DoubleType(), width)


def _splat(builder, x, width=WIDTH):
    """A vector of ``width`` (four) copies of the double x."""
    vec = _vector_type(width)
    i32 = ir.IntType(32)
    undef = ir.Constant(vec, ir.Undefined)
    broadcast = ir.Constant(ir.VectorType(i32, width), [0] * width)
    return builder.shuffle_vector(
        builder.insert_element(undef, x, ir.Constant(i32, 0)), undef, broadcast
    )


def _eight_sum(builder, p):
    """(((p0 + p1) + p2) + p3) + (((p4 + p5) + p6) + p7): the one order in which a block of
    eight weights' products is summed (:func:`head_block4`, :func:`head_run8`)."""
    first = builder.fadd(builder.fadd(builder.fadd(p[0], p[1]), p[2]), p[3])
    second = builder.fadd(builder.fadd(builder.fadd(p[4], p[5]), p[6]), p[7])
    return builder.fadd(first, second)


def _at(builder, data, index):
    """A vector pointer to the four doubles from data[index]."""
    return builder.bitcast(builder.gep(data, [index]), _vector_type().as_pointer())


@intrinsic
def head_block4(typingctx, h, lane, window, row, w0, w1, w2, w3, w4, w5, w6, w7):
    """h[lane : lane + 4] += (((w0 r0 + w1 r1) + w2 r2) + w3 r3) + (((w4 r4 + w5 r5) + w6 r6)
    + w7 r7), with rk = window[row + k, lane : lane + 4]: eight weights of a convolution's
    head against eight rows of its history, four lanes at once, each lane's sum in exactly
    this order (h: 1-d, window: 2-d [row, lane], both C-contiguous float64)."""
    _c_array(h, 1, "h")
    _c_array(window, 2, "window")
    for w in (w0, w1, w2, w3, w4, w5, w6, w7):
        if not isinstance(w, types.Float):
            raise TypingError(f"the weights are floats, not {w}")
    if not (isinstance(lane, types.Integer) and isinstance(row, types.Integer)):
        raise TypingError(f"lane and row are integers, not {lane} and {row}")
    sig = types.void(h, types.intp, window, types.intp, *(types.float64,) * 8)

    def codegen(context, builder, sig, args):
        h_ary = context.make_array(sig.args[0])(context, builder, args[0])
        w_ary = context.make_array(sig.args[2])(context, builder, args[2])
        lane_v, row_v = args[1], args[3]
        n_lanes = builder.extract_value(w_ary.shape, 1)

        def row_of(k):
            r = builder.add(row_v, ir.Constant(row_v.type, k))
            at = _at(builder, w_ary.data, builder.add(builder.mul(r, n_lanes), lane_v))
            return builder.load(at, align=8)

        p = [builder.fmul(_splat(builder, args[4 + k]), row_of(k)) for k in range(8)]
        at = _at(builder, h_ary.data, lane_v)
        total = builder.fadd(builder.load(at, align=8), _eight_sum(builder, p))
        builder.store(total, at, align=8)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def head_run8(typingctx, h, lane, window, first, wts, n_blocks):
    """h[lane : lane + 8] += the head's first 8 n_blocks weights wts[:8 n_blocks] against the
    rows window[first :, lane : lane + 8], eight weights at a time, each eight summed as
    :func:`head_block4` sums them and added to h in turn: eight lanes (two vectors) at once,
    each weight loaded and broadcast once for both, the sums kept in registers across the
    blocks. Every lane gets the bits of :func:`head_block4` called block after block
    (h, wts: 1-d; window: 2-d [row, lane]; all C-contiguous float64)."""
    _c_array(h, 1, "h")
    _c_array(wts, 1, "wts")
    _c_array(window, 2, "window")
    for name, ty in (("lane", lane), ("first", first), ("n_blocks", n_blocks)):
        if not isinstance(ty, types.Integer):
            raise TypingError(f"{name} is an integer, not {ty}")
    sig = types.void(h, types.intp, window, types.intp, wts, types.intp)

    def codegen(context, builder, sig, args):
        h_ary = context.make_array(sig.args[0])(context, builder, args[0])
        w_ary = context.make_array(sig.args[2])(context, builder, args[2])
        wt_ary = context.make_array(sig.args[4])(context, builder, args[4])
        lane_v, first_v, n_v = args[1], args[3], args[5]
        intp = lane_v.type
        n_lanes = builder.extract_value(w_ary.shape, 1)
        cols = [builder.add(lane_v, ir.Constant(intp, WIDTH * half)) for half in range(2)]
        h_at = [_at(builder, h_ary.data, col) for col in cols]
        acc = [cgutils.alloca_once_value(builder, builder.load(at, align=8)) for at in h_at]
        with cgutils.for_range(builder, n_v, intp=intp) as loop:
            m = builder.mul(loop.index, ir.Constant(intp, 8))
            w = [
                _splat(
                    builder,
                    builder.load(builder.gep(wt_ary.data, [builder.add(m, ir.Constant(intp, k))])),
                )
                for k in range(8)
            ]
            for half in range(2):
                p = []
                for k in range(8):
                    r = builder.add(builder.add(first_v, m), ir.Constant(intp, k))
                    at = _at(builder, w_ary.data, builder.add(builder.mul(r, n_lanes), cols[half]))
                    p.append(builder.fmul(w[k], builder.load(at, align=8)))
                block = _eight_sum(builder, p)
                builder.store(builder.fadd(builder.load(acc[half]), block), acc[half])
        for half in range(2):
            builder.store(builder.load(acc[half]), h_at[half], align=8)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def tail_block4(typingctx, h, lane, t_re, t_im, p, poles, residues, n_terms, entry):
    """The recursive tail of pair p's convolution, lanes lane .. lane + 3 at once: for k in
    0 .. n_terms - 1, with z = poles[p, k], c = residues[p, k] and the terms a = t_re + i
    t_im at [p, k, lane : lane + 4], the new terms tr = (Re z a_re + e) - Im z a_im, ti =
    Re z a_im + Im z a_re (e = entry[lane : lane + 4], the force entering the tail) are
    stored back and h[lane : lane + 4] += Re c tr - Im c ti, in this order in every lane.
    h, entry: 1-d; t_re, t_im: 3-d [pair, term, lane]; all C-contiguous float64; poles,
    residues: 2-d C-contiguous complex128 [pair, term]."""
    _c_array(h, 1, "h")
    _c_array(entry, 1, "entry")
    _c_array(t_re, 3, "t_re")
    _c_array(t_im, 3, "t_im")
    _c_array(poles, 2, "poles", types.complex128)
    _c_array(residues, 2, "residues", types.complex128)
    for name, ty in (("lane", lane), ("p", p), ("n_terms", n_terms)):
        if not isinstance(ty, types.Integer):
            raise TypingError(f"{name} is an integer, not {ty}")
    sig = types.void(h, types.intp, t_re, t_im, types.intp, poles, residues, types.intp, entry)

    def codegen(context, builder, sig, args):
        h_ary, tr_ary, ti_ary, pole_ary, res_ary, ent_ary = (
            context.make_array(sig.args[i])(context, builder, args[i]) for i in (0, 2, 3, 5, 6, 8)
        )
        lane_v, p_v, n_v = args[1], args[4], args[7]
        intp = lane_v.type
        n_max = builder.extract_value(tr_ary.shape, 1)
        n_lanes = builder.extract_value(tr_ary.shape, 2)
        n_poles = builder.extract_value(pole_ary.shape, 1)
        h_at = _at(builder, h_ary.data, lane_v)
        total = cgutils.alloca_once_value(builder, builder.load(h_at, align=8))
        ent = builder.load(_at(builder, ent_ary.data, lane_v), align=8)
        row = builder.mul(p_v, n_max)
        with cgutils.for_range(builder, n_v, intp=intp) as loop:
            k = loop.index
            at = builder.add(builder.mul(builder.add(row, k), n_lanes), lane_v)
            zk = builder.add(builder.mul(p_v, n_poles), k)
            z = builder.load(builder.gep(pole_ary.data, [zk]))
            c = builder.load(builder.gep(res_ary.data, [zk]))
            z_re, z_im = (_splat(builder, builder.extract_value(z, i)) for i in (0, 1))
            c_re, c_im = (_splat(builder, builder.extract_value(c, i)) for i in (0, 1))
            re_at, im_at = _at(builder, tr_ary.data, at), _at(builder, ti_ary.data, at)
            a_re = builder.load(re_at, align=8)
            a_im = builder.load(im_at, align=8)
            new_re = builder.fsub(
                builder.fadd(builder.fmul(z_re, a_re), ent), builder.fmul(z_im, a_im)
            )
            new_im = builder.fadd(builder.fmul(z_re, a_im), builder.fmul(z_im, a_re))
            builder.store(new_re, re_at, align=8)
            builder.store(new_im, im_at, align=8)
            step = builder.fsub(builder.fmul(c_re, new_re), builder.fmul(c_im, new_im))
            builder.store(builder.fadd(builder.load(total), step), total)
        builder.store(builder.load(total), h_at, align=8)
        return context.get_dummy_value()

    return sig, codegen


# The vehicle step's rows (:func:`frictionride.kernel._vehicle_predict_rows`): a work array of
# rows ROW_LANES lanes long, 1-d, C-contiguous float64; each operation below computes one row,
# wk[d * ROW_LANES : (d + 1) * ROW_LANES], from others (row indices d, x, y, ...), every lane by
# the IEEE operations written, in the order written. Eight lanes are one 512-bit vector, or
# two 256-bit ones where the CPU has no wider (the same bits).

#: The lanes of one row.
ROW_LANES = 8


def _row_type():
    return _vector_type(ROW_LANES)


def _row_at(builder, data, row):
    """A vector pointer to row ``row`` of a work array's data."""
    at = builder.gep(data, [builder.mul(row, ir.Constant(row.type, ROW_LANES))])
    return builder.bitcast(at, _row_type().as_pointer())


def _rowwise(wk, rows, scalars, body):
    """The signature and code of a row operation: row d of wk = body(builder, the rows'
    vectors, the scalars' splats), with the row indices then the scalars after (wk, d)."""
    _c_array(wk, 1, "wk")
    for ty in rows:
        if not isinstance(ty, types.Integer):
            raise TypingError(f"the rows are integers, not {ty}")
    for ty in scalars:
        if not isinstance(ty, types.Float):
            raise TypingError(f"the scalars are floats, not {ty}")
    n_rows = len(rows)
    sig = types.void(wk, types.intp, *(types.intp,) * n_rows, *(types.float64,) * len(scalars))

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        vals = [builder.load(_row_at(builder, ary.data, r), align=8) for r in args[2 : 2 + n_rows]]
        scal = [_splat(builder, x, ROW_LANES) for x in args[2 + n_rows :]]
        builder.store(body(builder, vals, scal), _row_at(builder, ary.data, args[1]), align=8)
        return context.get_dummy_value()

    return sig, codegen


def _zeros(value=0.0):
    return ir.Constant(_row_type(), [value] * ROW_LANES)


@intrinsic
def row_axpy(typingctx, wk, d, x, y, c):
    """Row d = x + c y."""
    return _rowwise(wk, (x, y), (c,), lambda b, v, s: b.fadd(v[0], b.fmul(s[0], v[1])))


@intrinsic
def row_verlet(typingctx, wk, d, z, v, a, h, hh):
    """Row d = (z + h v) + hh a (velocity Verlet's position, hh = 0.5 h h)."""
    return _rowwise(
        wk,
        (z, v, a),
        (h, hh),
        lambda b, v, s: b.fadd(b.fadd(v[0], b.fmul(s[0], v[1])), b.fmul(s[1], v[2])),
    )


@intrinsic
def row_trapezoid(typingctx, wk, d, v, a0, a1, c):
    """Row d = v + c (a0 + a1) (the trapezoid's velocity, c = 0.5 h)."""
    return _rowwise(
        wk, (v, a0, a1), (c,), lambda b, v, s: b.fadd(v[0], b.fmul(s[0], b.fadd(v[1], v[2])))
    )


@intrinsic
def row_sub2(typingctx, wk, d, x, y, z):
    """Row d = (x - y) - z."""
    return _rowwise(wk, (x, y, z), (), lambda b, v, s: b.fsub(b.fsub(v[0], v[1]), v[2]))


@intrinsic
def row_mul(typingctx, wk, d, x, y):
    """Row d = x y."""
    return _rowwise(wk, (x, y), (), lambda b, v, s: b.fmul(v[0], v[1]))


@intrinsic
def row_mul3(typingctx, wk, d, x, y, z):
    """Row d = (x y) z."""
    return _rowwise(wk, (x, y, z), (), lambda b, v, s: b.fmul(b.fmul(v[0], v[1]), v[2]))


@intrinsic
def row_dot2(typingctx, wk, d, x, y, z, u):
    """Row d = x y + z u."""
    return _rowwise(
        wk, (x, y, z, u), (), lambda b, v, s: b.fadd(b.fmul(v[0], v[1]), b.fmul(v[2], v[3]))
    )


@intrinsic
def row_div(typingctx, wk, d, x, y):
    """Row d = x / y."""
    return _rowwise(wk, (x, y), (), lambda b, v, s: b.fdiv(v[0], v[1]))


@intrinsic
def row_one_minus(typingctx, wk, d, x):
    """Row d = 1 - x."""
    return _rowwise(wk, (x,), (), lambda b, v, s: b.fsub(_zeros(1.0), v[0]))


def _limit(b, v, s):
    x = b.fadd(v[0], b.fmul(v[1], v[2]))
    return b.select(b.fcmp_ordered(">", x, _zeros()), x, _zeros())


@intrinsic
def row_limit(typingctx, wk, d, f, slope, z):
    """Row d = max(0, f + slope z), as Python's max(0.0, x) (0 for NaN and -0)."""
    return _rowwise(wk, (f, slope, z), (), _limit)


@intrinsic
def row_select(typingctx, wk, d, cond, x, y):
    """Row d = x where cond != 0 (NaN included), else y."""
    return _rowwise(
        wk,
        (cond, x, y),
        (),
        lambda b, v, s: b.select(b.fcmp_unordered("!=", v[0], _zeros()), v[1], v[2]),
    )


def _switch_flag(b, v, s):
    flag, force, limit, sign, rate, stuck, friction = v
    fabs = cgutils.get_or_insert_function(
        b.module, ir.FunctionType(_row_type(), [_row_type()]), f"llvm.fabs.v{ROW_LANES}f64"
    )
    over = b.fcmp_ordered(">", b.call(fabs, [force]), limit)
    rest = b.fcmp_ordered("<=", b.fmul(sign, rate), _zeros())
    hit = b.select(b.fcmp_unordered("!=", stuck, _zeros()), over, rest)
    hit = b.and_(hit, b.fcmp_unordered("!=", friction, _zeros()))
    return b.select(hit, _zeros(1.0), flag)


@intrinsic
def row_switch_flag(typingctx, wk, d, flag, force, limit, sign, rate, stuck, friction):
    """Row d = 1 where an element with friction (friction != 0) switches, else flag: stuck
    (stuck != 0) with |force| > limit, or slipping with sign rate <= 0."""
    return _rowwise(wk, (flag, force, limit, sign, rate, stuck, friction), (), _switch_flag)


def _fold(wk, d, init, a0, sa, b0, sb, n, subtract):
    _c_array(wk, 1, "wk")
    for ty in (d, init, a0, sa, b0, sb, n):
        if not isinstance(ty, types.Integer):
            raise TypingError(f"the rows, strides and count are integers, not {ty}")
    sig = types.void(wk, *(types.intp,) * 7)

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        d_v, init_v, a0_v, sa_v, b0_v, sb_v, n_v = args[1:]
        intp = d_v.type
        none = builder.icmp_signed("<", init_v, ir.Constant(intp, 0))
        start = builder.load(_row_at(builder, ary.data, builder.select(none, d_v, init_v)), align=8)
        acc = cgutils.alloca_once_value(builder, builder.select(none, _zeros(), start))
        with cgutils.for_range(builder, n_v, intp=intp) as loop:
            k = loop.index
            x = builder.load(
                _row_at(builder, ary.data, builder.add(a0_v, builder.mul(k, sa_v))), align=8
            )
            y = builder.load(
                _row_at(builder, ary.data, builder.add(b0_v, builder.mul(k, sb_v))), align=8
            )
            p = builder.fmul(x, y)
            cur = builder.load(acc)
            builder.store(builder.fsub(cur, p) if subtract else builder.fadd(cur, p), acc)
        builder.store(builder.load(acc), _row_at(builder, ary.data, d_v), align=8)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def row_madd(typingctx, wk, d, init, a0, sa, b0, sb, n):
    """Row d = s + x_0 y_0 + ... + x_(n-1) y_(n-1), added in this order, with x_k row a0 + k
    sa, y_k row b0 + k sb and s row init (0.0 where init < 0)."""
    return _fold(wk, d, init, a0, sa, b0, sb, n, False)


@intrinsic
def row_msub(typingctx, wk, d, init, a0, sa, b0, sb, n):
    """Row d = s - x_0 y_0 - ... - x_(n-1) y_(n-1), taken in this order (:func:`row_madd`)."""
    return _fold(wk, d, init, a0, sa, b0, sb, n, True)


__all__ = [
    "ROW_LANES",
    "WIDTH",
    "head_block4",
    "head_run8",
    "row_axpy",
    "row_div",
    "row_dot2",
    "row_limit",
    "row_madd",
    "row_msub",
    "row_mul",
    "row_mul3",
    "row_one_minus",
    "row_select",
    "row_sub2",
    "row_switch_flag",
    "row_trapezoid",
    "row_verlet",
    "tail_block4",
]
