"""MATLAB .fis files, Mamdani subset: trimf/trapmf, min/max/centroid, rule lines.

read_fis(text, source) -> FuzzySystem, write_fis(system) -> text. Any line
that cannot be taken raises FisError naming the source, the line number and
the reason, so a controller moves between this project and MATLAB safely.
"""
from shared.fuzzy.system import FuzzySystem, Rule, Variable, check_rule
from shared.fuzzy.terms import FuzzyError, Term

REQUIRED_METHODS = {
    "AndMethod": "min", "OrMethod": "max", "ImpMethod": "min",
    "AggMethod": "max", "DefuzzMethod": "centroid",
}


class FisError(FuzzyError):
    pass


def _unquote(value):
    value = value.strip()
    if len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"":
        return value[1:-1]
    return value


def _numbers(text, where):
    text = text.strip()
    if not (text.startswith("[") and text.endswith("]")):
        raise FisError(f"{where}: expected a bracketed list of numbers, got '{text}'")
    try:
        return [float(p) for p in text[1:-1].replace(",", " ").split()]
    except ValueError:
        raise FisError(f"{where}: not a list of numbers: '{text}'")


def _int(text, where):
    try:
        return int(text.strip())
    except ValueError:
        raise FisError(f"{where}: expected an integer, got '{text.strip()}'")


def _number_suffix(text, prefix):
    """The n of 'Input12' / 'MF3' as an int, or None. ASCII digits only: '²'
    and other Unicode digits pass str.isdigit() but int() refuses them."""
    if not text.startswith(prefix):
        return None
    digits = text[len(prefix):]
    if not digits or any(c < "0" or c > "9" for c in digits):
        return None
    return int(digits)


def read_fis(text, source="<fis>"):
    if text.startswith("\ufeff"):     # a UTF-8 byte order mark, as some Windows editors write
        text = text[1:]
    sections = []      # (name, line_no, {key: (value, line_no)})
    rules = []         # (line_no, text)
    current = None
    for line_no, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("%") or line.startswith("#"):
            continue
        where = f"{source}:{line_no}"
        if line.startswith("[") and line.endswith("]"):
            current = (line[1:-1].strip(), line_no, {})
            for earlier in sections:
                if earlier[0] == current[0]:
                    raise FisError(f"{where}: a second [{current[0]}] section (the first is at "
                                   f"line {earlier[1]}): merge them into one")
            sections.append(current)
            continue
        if current is None:
            raise FisError(f"{where}: text before the first [section]")
        if current[0] == "Rules":
            rules.append((line_no, line))
            continue
        if "=" not in line:
            raise FisError(f"{where}: expected 'Key=value', got '{line}'")
        key, value = line.split("=", 1)
        key = key.strip()
        if key in current[2]:
            raise FisError(f"{where}: [{current[0]}] has {key} twice (lines "
                           f"{current[2][key][1]} and {line_no}): keep one")
        current[2][key] = (value.strip(), line_no)

    def get(section, key, name_for_error):
        entries = section[2]
        if key not in entries:
            raise FisError(f"{source}:{section[1]}: [{section[0]}] has no {key} "
                           f"({name_for_error})")
        return entries[key]

    system_sections = [s for s in sections if s[0] == "System"]
    if not system_sections:
        raise FisError(f"{source}: no [System] section: is this a .fis file?")
    system = system_sections[0]
    kind, line_no = get(system, "Type", "mamdani expected")
    if _unquote(kind).lower() != "mamdani":
        raise FisError(f"{source}:{line_no}: Type {kind} is not supported (mamdani only)")
    for key, expected in REQUIRED_METHODS.items():
        if key in system[2]:
            value, line_no = system[2][key]
            if _unquote(value).lower() != expected:
                raise FisError(f"{source}:{line_no}: {key}={value} is not supported "
                               f"(the Mamdani subset uses {expected})")
    name = _unquote(system[2].get("Name", ("fis", 0))[0])

    def variables(prefix):
        found = []
        for section in sections:
            number = _number_suffix(section[0], prefix)
            if number is not None:
                found.append((number, section))
        found.sort(key=lambda item: item[0])
        result = []
        for expected_number, (number, section) in enumerate(found, 1):
            if number != expected_number:
                raise FisError(f"{source}:{section[1]}: [{prefix}{number}] out of order "
                               f"(expected [{prefix}{expected_number}])")
            result.append(_variable(section, source, get))
        return result

    for section in sections:
        for prefix in ("Input", "Output"):
            if section[0].startswith(prefix) and _number_suffix(section[0], prefix) is None:
                raise FisError(f"{source}:{section[1]}: [{section[0]}] is no section name: "
                               f"variables are [{prefix}1], [{prefix}2], ... in ASCII digits")
    inputs = variables("Input")
    outputs = variables("Output")
    if not inputs or not outputs:
        raise FisError(f"{source}: needs at least one [Input1] and one [Output1]")
    seen = {}
    for var in inputs + outputs:
        if var.name in seen:
            first_line = seen[var.name]
            raise FisError(f"{var.where}: a second variable named '{var.name}' (the first is at "
                           f"line {first_line}): give each a name of its own")
        seen[var.name] = var.where[len(source) + 1:]
    for key, have in (("NumInputs", inputs), ("NumOutputs", outputs)):
        if key in system[2]:
            value, line_no = system[2][key]
            if _int(value, f"{source}:{line_no}") != len(have):
                raise FisError(f"{source}:{line_no}: {key}={value} but the file has "
                               f"{len(have)} such sections")
    parsed_rules = [_rule(line_no, line, source, inputs, outputs) for line_no, line in rules]
    if "NumRules" in system[2]:
        value, line_no = system[2]["NumRules"]
        if _int(value, f"{source}:{line_no}") != len(parsed_rules):
            raise FisError(f"{source}:{line_no}: NumRules={value} but [Rules] has "
                           f"{len(parsed_rules)} lines")
    try:
        return FuzzySystem(name, inputs, outputs, parsed_rules)
    except FisError:
        raise
    except FuzzyError as error:
        raise FisError(f"{source}: {error}")


def _variable(section, source, get):
    name, _ = get(section, "Name", "the variable's name")
    range_text, range_line = get(section, "Range", "the variable's range")
    bounds = _numbers(range_text, f"{source}:{range_line}")
    if len(bounds) != 2:
        raise FisError(f"{source}:{range_line}: Range needs 2 numbers, got {len(bounds)}")
    terms = []
    for key in section[2]:
        if key.startswith("MF") and _number_suffix(key, "MF") is None:
            raise FisError(f"{source}:{section[2][key][1]}: '{key}' is no MF key: MF keys are "
                           f"MF1, MF2, ... in ASCII digits")
    mf_keys = sorted((k for k in section[2] if _number_suffix(k, "MF") is not None),
                     key=lambda k: _number_suffix(k, "MF"))
    for expected, key in enumerate(mf_keys, 1):
        value, line_no = section[2][key]
        where = f"{source}:{line_no}"
        if _number_suffix(key, "MF") != expected:
            raise FisError(f"{where}: {key} out of order (expected MF{expected})")
        if ":" not in value or "," not in value:
            raise FisError(f"{where}: expected MF{expected}='name':'type',[params], "
                           f"got '{value}'")
        term_name, rest = value.split(":", 1)
        shape, params = rest.split(",", 1)
        try:
            term = Term(_unquote(term_name), _unquote(shape), _numbers(params, where))
            term.where = where              # so later checks (the fixed path) can name the line
            terms.append(term)
        except FisError:
            raise
        except FuzzyError as error:
            raise FisError(f"{where}: {error}")
    if "NumMFs" in section[2]:
        value, line_no = section[2]["NumMFs"]
        if _int(value, f"{source}:{line_no}") != len(terms):
            raise FisError(f"{source}:{line_no}: NumMFs={value} but {len(terms)} MF lines")
    try:
        variable = Variable(_unquote(name), bounds[0], bounds[1], terms)
    except FuzzyError as error:
        raise FisError(f"{source}:{range_line}: {error}")
    variable.where = f"{source}:{section[1]}"
    return variable


def _rule_index(text):
    value = float(text)             # MATLAB writes "1" or "1.0"; "1.5" is no set
    if value != int(value):
        raise ValueError(text)
    return int(value)


def _rule(line_no, line, source, inputs, outputs):
    where = f"{source}:{line_no}"
    try:
        head, connective = line.rsplit(":", 1)
        head, weight = head.rsplit("(", 1)
        weight = float(weight.strip().rstrip(")"))
        antecedent_text, consequent_text = head.split(",", 1)
        antecedent = [_rule_index(a) for a in antecedent_text.split()]
        consequent = [_rule_index(c) for c in consequent_text.replace(",", " ").split()]
        connective_code = int(connective.strip())
    except (ValueError, OverflowError):
        raise FisError(f"{where}: a rule line reads 'a1 a2, c1 c2 (weight) : 1|2', "
                       f"got '{line}'")
    if connective_code not in (1, 2):
        raise FisError(f"{where}: connective must be 1 (AND) or 2 (OR), got {connective_code}")
    try:
        rule = Rule(antecedent, consequent, weight, "and" if connective_code == 1 else "or")
        check_rule(rule, inputs, outputs)
    except FuzzyError as error:
        raise FisError(f"{where}: {error}")
    return rule


def _format_number(x):
    return repr(float(x)) if x != int(x) else str(int(x))


def write_fis(system):
    lines = [
        "[System]", f"Name='{system.name}'", "Type='mamdani'", "Version=2.0",
        f"NumInputs={len(system.inputs)}", f"NumOutputs={len(system.outputs)}",
        f"NumRules={len(system.rules)}", "AndMethod='min'", "OrMethod='max'",
        "ImpMethod='min'", "AggMethod='max'", "DefuzzMethod='centroid'", "",
    ]
    for prefix, variables in (("Input", system.inputs), ("Output", system.outputs)):
        for number, var in enumerate(variables, 1):
            lines += [f"[{prefix}{number}]", f"Name='{var.name}'",
                      f"Range=[{_format_number(var.low)} {_format_number(var.high)}]",
                      f"NumMFs={len(var.terms)}"]
            for k, term in enumerate(var.terms, 1):
                params = " ".join(_format_number(p) for p in term.params)
                lines.append(f"MF{k}='{term.name}':'{term.shape}',[{params}]")
            lines.append("")
    lines.append("[Rules]")
    for rule in system.rules:
        antecedent = " ".join(str(a) for a in rule.antecedent)
        consequent = " ".join(str(c) for c in rule.consequent)
        connective = 1 if rule.connective == "and" else 2
        lines.append(f"{antecedent}, {consequent} ({_format_number(rule.weight)}) : {connective}")
    return "\n".join(lines) + "\n"
