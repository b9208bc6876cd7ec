r"""The model's constitutive laws as named sympy expressions, and user variants of them.

The paper's model (:mod:`stability.model`) is put together from four laws,
each a function of one variable:

==============  ==========  ===========================================  ======================
law             variable    the paper's law                              its effect switch
==============  ==========  ===========================================  ======================
``elastic``     ``eps``     ``E*eps + kappa*eps**3``                     ``nonlinear_elasticity``
``activation``  ``c``       ``c`` (``g`` with ``coupling="integrated"``)  —
``softening``   ``eps``     ``1 - eps/eps_sigma``                        ``strain_softening``
``release``     ``eps``     ``1 + eps/eps_c``                            ``stretch_release``
==============  ==========  ===========================================  ======================

so that :math:`\sigma_e=\mathrm{elastic}(\epsilon)+\eta\,\partial_t\epsilon`,
:math:`\sigma_c=\sigma_0\,\mathrm{activation}(c/c^*)\,\mathrm{softening}(\epsilon)`
and the release rate is :math:`p_c\,\mathrm{release}(\epsilon)`.  ``c`` is the
local concentration over its uniform value, ``g`` the integrated amount over
its uniform value.  With an effect switched off its law takes its switched-off
form (``E*eps``, ``1``, ``1``), and a scene may not replace it.

A variant replaces laws by expressions in text (a scene's ``[model.laws]``),
with constants of its own (``[model.constants]``).  The text is parsed here
without evaluating code: Python's :mod:`ast` reads it, and only numbers,
``+ - * / **``, parentheses, the law's variable, the parameter names of
:mod:`stability.parameters`, the variant's constants and the functions
``exp log sqrt tanh`` are accepted.  Number literals become exact rationals
(``0.8`` is ``4/5``) and so do the constants, so that sympy derives the
variant's closed forms exactly; a constant is therefore part of the model, not
a parameter (a new value is a new model).
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import sympy as sp

__all__ = [
    "LAWS",
    "LAW_EFFECT",
    "FUNCTIONS",
    "EPS",
    "C",
    "G",
    "Laws",
    "LawError",
    "PAPER_LAWS",
    "names_in",
    "parse_law",
]

#: The names of the laws a variant may replace.
LAWS: tuple[str, ...] = ("elastic", "activation", "softening", "release")
#: The effect switch whose term each law is (``None``: always on).
LAW_EFFECT: dict[str, str | None] = {
    "elastic": "nonlinear_elasticity",
    "activation": None,
    "softening": "strain_softening",
    "release": "stretch_release",
}
#: The functions a law may call.
FUNCTIONS: dict[str, sp.Function] = {"exp": sp.exp, "log": sp.log, "sqrt": sp.sqrt, "tanh": sp.tanh}

#: The laws' variables: strain, local concentration c/c*, integrated amount C/C*.
EPS, C, G = sp.symbols("eps c g", real=True)

# The paper's laws as text, read by the same parser as a variant's.
_PAPER_TEXT = {
    "elastic": "E*eps + kappa*eps**3",
    "activation": "c",
    "softening": "1 - eps/eps_sigma",
    "release": "1 + eps/eps_c",
}
# Each law with its effect switched off.
_OFF_TEXT = {"elastic": "E*eps", "softening": "1", "release": "1"}


class LawError(ValueError):
    """A law that cannot be used; the message is one line."""


def law_variable(law: str, coupling: str = "local") -> sp.Symbol:
    """The variable of ``law``: ``c`` (or ``g`` under integrated coupling) for the activation."""
    if law == "activation":
        return G if coupling == "integrated" else C
    return EPS


def _parameter_symbols() -> dict[str, sp.Symbol]:
    from .model import SYMBOLS  # model imports this module

    return SYMBOLS


_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
#: The largest constant exponent: exact rationals make ``9**9**9`` a huge integer.
MAX_EXPONENT = 64


def names_in(text: str) -> set[str]:
    """The names an expression ``text`` uses (variables, parameters, constants,
    functions); empty for a text that is not an expression (parse it for the error)."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        return set()
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}


def parse_law(text: str, names: Mapping[str, sp.Expr]) -> sp.Expr:
    """Parse ``text`` into a sympy expression, allowing only ``names`` and :data:`FUNCTIONS`.

    Nothing is evaluated: the text is read by :func:`ast.parse` and its tree
    is translated node by node, so an attribute, a subscript, a keyword or a
    call of anything but ``exp log sqrt tanh`` is refused.

    Raises
    ------
    LawError
        One line saying what is not allowed.
    """
    if not isinstance(text, str):
        raise LawError(f"a law is a string, not {type(text).__name__}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise LawError(f"is not an expression ({exc.msg}): {text!r}") from None

    def walk(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            if not math.isfinite(node.value):
                raise LawError(f"number {node.value!r} is not finite")
            # Exact: the text of the literal, not its binary float.
            return sp.Rational(ast.get_source_segment(text.strip(), node) or repr(node.value))
        if isinstance(node, ast.Name):
            if node.id in names:
                return names[node.id]
            if node.id in FUNCTIONS:
                raise LawError(f"function {node.id!r} must be called: {node.id}(...)")
            known = ", ".join(sorted(names))
            raise LawError(f"unknown name {node.id!r} (known: {known})")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = walk(node.operand)
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            left, right = walk(node.left), walk(node.right)
            if isinstance(node.op, ast.Pow) and right.is_number and abs(right) > MAX_EXPONENT:
                raise LawError(f"exponent {right} is larger than {MAX_EXPONENT} in magnitude")
            return _BINARY[type(node.op)](left, right)
        if isinstance(node, ast.Call):
            fn = node.func.id if isinstance(node.func, ast.Name) else None
            if fn not in FUNCTIONS:
                what = fn if fn else ast.unparse(node.func)
                raise LawError(f"call of {what!r} is not allowed (allowed: exp, log, sqrt, tanh)")
            if node.keywords or len(node.args) != 1:
                raise LawError(f"{fn} takes exactly one argument")
            return FUNCTIONS[fn](walk(node.args[0]))
        if isinstance(node, ast.Attribute):
            raise LawError(f"attribute access {ast.unparse(node)!r} is not allowed")
        what = ast.unparse(node)
        raise LawError(
            f"{what!r} is not allowed (numbers, + - * / **, names and exp log sqrt tanh)"
        )

    return sp.sympify(walk(tree))


@dataclass(frozen=True)
class Laws:
    """The laws that replace the paper's, and the constants they use.

    Hashable (it keys compiled programs and derivation caches).

    Parameters
    ----------
    given
        ``(law, text)`` pairs, sorted by law name; laws not given are the paper's.
    constants
        ``(name, value)`` pairs of the variant's own constants, sorted by name.
    """

    given: tuple[tuple[str, str], ...] = ()
    constants: tuple[tuple[str, float], ...] = ()

    @classmethod
    def from_tables(
        cls,
        laws: Mapping[str, str] | None = None,
        constants: Mapping[str, float] | None = None,
        coupling: str = "local",
    ) -> Laws:
        """Build from a scene's ``[model.laws]`` and ``[model.constants]`` tables (validated)."""
        out = cls(
            given=tuple(sorted((laws or {}).items())),
            constants=tuple(sorted((constants or {}).items())),
        )
        out.validate(coupling)
        return out

    @property
    def is_paper(self) -> bool:
        return not self.given

    def validate(self, coupling: str = "local") -> None:
        """Check names, constants and that every given law parses (not yet its values).

        ``coupling`` decides the activation's variable (``c`` or ``g``).

        Raises
        ------
        LawError
            One line, starting with the key at fault (``laws.activation: ...``).
        """
        params = _parameter_symbols()
        reserved = set(params) | set(FUNCTIONS) | {"eps", "c", "g"}
        for name, value in self.constants:
            if not (isinstance(name, str) and name.isidentifier()) or name.startswith("_"):
                raise LawError(f"constants.{name}: not a valid name")
            if name in reserved:
                raise LawError(
                    f"constants.{name}: the name is taken (a parameter, variable or function)"
                )
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise LawError(f"constants.{name}: must be a number, not {value!r}")
            if not math.isfinite(value):
                raise LawError(f"constants.{name}: must be finite, not {value!r}")
        for law, _text in self.given:
            if law not in LAWS:
                raise LawError(f"laws.{law}: unknown law (known: {', '.join(LAWS)})")
        unused = set(dict(self.constants))
        for law, text in self.given:
            self.expression(law, coupling)  # raises on a bad text
            unused -= names_in(text)
        if unused:
            raise LawError(f"constants.{sorted(unused)[0]}: not used by any law")

    @cached_property
    def _constant_values(self) -> dict[sp.Symbol, sp.Rational]:
        return {sp.Symbol(n, real=True): sp.Rational(repr(float(v))) for n, v in self.constants}

    def expression(self, law: str, coupling: str = "local", effects=None) -> sp.Expr:
        """The sympy expression of ``law`` (in :func:`law_variable` and the parameter symbols).

        ``effects`` given: the law's switched-off form where its effect is off
        (a given law whose effect is off is refused).
        """
        effect = LAW_EFFECT[law]
        given = dict(self.given)
        if effects is not None and effect is not None and effect not in effects:
            if law in given:
                raise LawError(f"laws.{law}: replaces the {effect} term, which is switched off")
            text = _OFF_TEXT[law]
        else:
            var = law_variable(law, coupling)
            text = given.get(law, _PAPER_TEXT[law] if law != "activation" else str(var))
        var = law_variable(law, coupling)
        names: dict[str, sp.Expr] = {str(var): var}
        names.update(_parameter_symbols())
        names.update({str(s): v for s, v in self._constant_values.items()})
        try:
            return parse_law(text, names)
        except LawError as exc:
            raise LawError(f"laws.{law}: {exc}") from None

    def differs(self) -> list[str]:
        """The names of the laws that differ from the paper's."""
        return [law for law, _ in self.given]

    def check_at(self, values: Mapping[str, float], coupling: str, effects) -> None:
        """Refuse laws that are not finite or not differentiable at the uniform state.

        ``values`` maps parameter names to numbers.  The uniform state is
        ``eps = 0``, ``c = g = 1``; the release law must equal 1 there (else
        the uniform state is not the one the model is linearised about).

        Raises
        ------
        LawError
            One line naming the law and what is wrong.
        """
        subs = {sym: values[name] for name, sym in _parameter_symbols().items() if name in values}
        given = dict(self.given)
        for law in LAWS:
            if law not in given:
                continue
            expr = self.expression(law, coupling, effects).subs(subs)
            var = law_variable(law, coupling)
            at = 0 if var == EPS else 1
            for what, e in (("value", expr), ("derivative", sp.diff(expr, var))):
                number = _number(e.subs(var, at))
                if not (math.isfinite(number.real) and abs(number.imag) <= 1e-12):
                    raise LawError(
                        f"laws.{law}: its {what} is not finite and real at the uniform"
                        f" state ({var} = {at})"
                    )
            released = _number(expr.subs(var, at)).real
            if law == "release" and abs(released - 1) > 1e-12:
                raise LawError(
                    f"laws.release: must equal 1 at eps = 0 (it is {released:.6g}),"
                    " or the uniform state moves"
                )


def _number(expr: sp.Expr) -> complex:
    """``expr`` (no free symbols left) as a complex number; NaN if it is not one."""
    try:
        return complex(expr.evalf())
    except (TypeError, ValueError):
        return complex("nan")


#: The paper's laws.
PAPER_LAWS = Laws()
