"""The fault suite's table of classes and outcomes, printed at the end of the run."""


def pytest_terminal_summary(terminalreporter):
    """Print the rows the fault-injection tests recorded (a markdown table)."""
    from test_fault_injection import OUTCOMES

    if OUTCOMES:
        terminalreporter.write_line("")
        terminalreporter.write_line("| fault class | case | outcome |")
        terminalreporter.write_line("|---|---|---|")
        for row in OUTCOMES:
            terminalreporter.write_line("| " + " | ".join(row) + " |")
