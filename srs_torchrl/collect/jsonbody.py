"""Reading a request body as a JSON object, strictly, with an error that says what is wrong in plain words.

:func:`read_json_object` is the one door of every JSON request: the body must be UTF-8 text
(invalid bytes, and UTF-8-encoded surrogates, are refused), valid JSON without ``NaN`` or
``Infinity``, an object, and no text in it may hold a lone surrogate (``"\\ud800"``: half of a
UTF-16 pair, which no database or terminal can store or show). An integer of more than
:data:`MAX_DIGITS` digits is not converted (Python refuses above 4300 digits, with a message
about its own settings); it becomes a :class:`LongNumber`, which no field accepts, so the
field's own check names it ("subgoal 1: 'row' must be a whole number, got a 5000-digit number").

Errors are :class:`~srs_torchrl.collect.tasks.SubmissionError` with status 400 (the body is not
JSON text) or 422 (it is, but not an object).
"""
from __future__ import annotations

import json

from srs_torchrl.collect.tasks import LongNumber, SubmissionError, json_kind

__all__ = ["MAX_DIGITS", "read_json_object"]

#: The most digits an integer in a request may have (a map row or a coordinate needs a handful).
MAX_DIGITS = 30


def _parse_int(text: str):
    digits = len(text.lstrip("-"))
    return LongNumber(digits) if digits > MAX_DIGITS else int(text)


def _no_constants(name: str):  # Python's json accepts NaN and Infinity; JSON itself does not
    raise ValueError(f"{name} is not valid JSON (numbers must be finite)")


def _lone_surrogate(text: str) -> str | None:
    for ch in text:
        if "\ud800" <= ch <= "\udfff":
            return f"\\u{ord(ch):04x}"
    return None


def _check_text(value, where: str) -> None:
    """Raises if any text in ``value`` (keys included) holds a lone surrogate; ``where`` names it."""
    if isinstance(value, str):
        bad = _lone_surrogate(value)
        if bad:
            raise SubmissionError(f"{where} is not valid text: it holds a lone surrogate ({bad}, half of a UTF-16 "
                                  f"pair); expected Unicode text", status=400)
    elif isinstance(value, list):
        for k, item in enumerate(value, start=1):
            _check_text(item, f"{where} item {k}")
    elif isinstance(value, dict):
        for key, item in value.items():
            if _lone_surrogate(key):
                raise SubmissionError(f"a field name in {where} is not valid text: it holds a lone surrogate "
                                      f"({_lone_surrogate(key)}); expected Unicode text", status=400)
            _check_text(item, f"{where} field {key!r}" if where != "the body" else f"{key!r}")


def read_json_object(raw: bytes) -> dict:
    """The request body ``raw`` as a JSON object, or a :class:`SubmissionError` saying why not.

    Examples:
        >>> read_json_object(b'{"participant": "ab", "subgoals": []}')
        {'participant': 'ab', 'subgoals': []}
        >>> read_json_object(b'{"answer": "\\\\ud800"}')
        Traceback (most recent call last):
        ...
        srs_torchrl.collect.tasks.SubmissionError: 'answer' is not valid text: it holds a lone surrogate (\\ud800, ...
        >>> read_json_object(b"null")
        Traceback (most recent call last):
        ...
        srs_torchrl.collect.tasks.SubmissionError: expected a JSON object ({"participant": ..., ...}), got null
    """
    if not raw.strip():
        raise SubmissionError("the request body is empty: expected a JSON object", status=400)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SubmissionError(f"the request body is not UTF-8 text: byte {raw[e.start]:#04x} at position {e.start} "
                              f"cannot be read as UTF-8", status=400) from None
    try:
        payload = json.loads(text, parse_constant=_no_constants, parse_int=_parse_int)
    except RecursionError:
        raise SubmissionError("the request body is not valid JSON: it is nested too deeply", status=400) from None
    except ValueError as e:
        raise SubmissionError(f"the request body is not valid JSON: {str(e)[:120]}", status=400) from None
    if not isinstance(payload, dict):
        raise SubmissionError(f'expected a JSON object ({{"participant": ..., ...}}), got {json_kind(payload)}')
    try:
        _check_text(payload, "the body")
    except RecursionError:
        raise SubmissionError("the request body is nested too deeply", status=400) from None
    return payload
