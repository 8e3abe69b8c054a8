"""Certificate files (format v1): whitelist expression parser, schema validation, atomic I/O.

This package never imports sympy or the modelling layers, so that the independent verifier
(:mod:`sos_sim.verify`) can use it without trusting the code that produced a certificate.

    read_certificate(path) -> Certificate        validate_certificate(dict) -> Certificate
    write_certificate(cert_or_dict, path)        parse_expression(text, names) -> Node
"""

from .acceptance import TOLERANCES, UNBOUNDED_LAW, Tolerances, UnboundedLaw
from .errors import (CertificateError, CertificateExpressionError, CertificateFileError,
                     CertificateSchemaError)
from .expression import (Add, Call, Div, Mul, Neg, Node, Num, Pow, Sub, Var, differentiate,
                         evaluate, evaluate_many, free_names, parse_expression, to_text)
from .io import (MAX_BYTES, MAX_JSON_DEPTH, dumps_certificate, load_certificate, loads_json,
                 read_certificate, write_certificate)
from .model import (Certificate, Constants, Domain, MatrixVariable, PolyMatrix, Problem,
                    SystemSpec)
from .schema import FORMAT, VERSION, validate_certificate

__all__ = [
    "TOLERANCES", "UNBOUNDED_LAW", "Tolerances", "UnboundedLaw",
    "CertificateError", "CertificateExpressionError", "CertificateFileError",
    "CertificateSchemaError",
    "Add", "Call", "Div", "Mul", "Neg", "Node", "Num", "Pow", "Sub", "Var", "differentiate",
    "evaluate", "evaluate_many", "free_names", "parse_expression", "to_text",
    "MAX_BYTES", "MAX_JSON_DEPTH", "dumps_certificate", "load_certificate", "loads_json",
    "read_certificate", "write_certificate",
    "Certificate", "Constants", "Domain", "MatrixVariable", "PolyMatrix", "Problem", "SystemSpec",
    "FORMAT", "VERSION", "validate_certificate",
]
