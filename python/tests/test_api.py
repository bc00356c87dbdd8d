"""The public API: docstrings, runnable examples, and stubs that match the runtime."""

import ast
import doctest
import inspect
import pathlib

import pytest

import pmcts
from pmcts import GaussianProcess, Plan, Planner, RootChild, experiment, gp, pareto, planner

PACKAGE_DIR = pathlib.Path(pmcts.__file__).parent
PUBLIC_FUNCTIONS = [pareto.non_dominated, pareto.hypervolume, experiment.run_experiment]
PUBLIC_METHODS = ["fit", "predict", "add_samples", "fit_hyperparameters"]
PROPERTIES = ["n_samples", "input_dim", "kernel", "signal_variance", "length_scale",
              "noise_variance", "normalize_output", "log_marginal_likelihood", "jitter"]


# The public methods and properties of the classes of pmcts.planner.
PLANNER_CLASSES = {
    "Planner": (["observe", "plan", "estimate", "predict", "update_model", "save", "load", "join_team",
                 "announce", "teammate_plan", "observe_teammate", "set_min_separation"],
                ["samples", "n_samples", "n_decisions", "n_primitives", "area", "planning_shape",
                 "mission", "planner", "robot", "n_own_samples", "teammate_plans"]),
    "Plan": ([], ["primitive", "motion", "waypoints", "path_end", "path_length", "pareto_set",
                  "root", "iterations", "non_finite_returns", "model_update",
                  "model_update_error", "elapsed"]),
    "RootChild": ([], ["primitive", "visits", "mean_return"]),
}


def test_package_exports():
    assert set(pmcts.__all__) == {"GaussianProcess", "Plan", "Planner", "PmctsError",
                                  "RootChild", "StuckError", "experiment", "gp", "pareto",
                                  "planner", "run_experiment", "__version__"}
    assert pmcts.GaussianProcess is gp.GaussianProcess
    assert pmcts.Planner is planner.Planner and pmcts.Plan is planner.Plan
    assert pmcts.RootChild is planner.RootChild
    assert pmcts.run_experiment is experiment.run_experiment
    assert pmcts.run_experiment.__module__ == "pmcts.experiment"
    assert isinstance(pmcts.__version__, str) and pmcts.__version__.count(".") == 2
    assert (PACKAGE_DIR / "py.typed").exists()


@pytest.mark.parametrize("function", PUBLIC_FUNCTIONS, ids=lambda f: f.__name__)
def test_functions_have_numpydoc_docstrings(function):
    doc = inspect.getdoc(function)
    for section in ["Parameters\n----------", "Returns\n-------", "Raises\n------",
                    "Examples\n--------"]:
        assert section in doc, (function.__name__, section)


@pytest.mark.parametrize("name", PUBLIC_METHODS)
def test_methods_have_numpydoc_docstrings(name):
    doc = inspect.getdoc(getattr(GaussianProcess, name))
    for section in ["Parameters\n----------", "Returns\n-------", "Raises\n------"]:
        assert section in doc, (name, section)


@pytest.mark.parametrize("name", PLANNER_CLASSES["Planner"][0])
def test_planner_methods_have_numpydoc_docstrings(name):
    doc = inspect.getdoc(getattr(Planner, name))
    sections = ["Raises\n------"]
    if name != "update_model":
        sections.append("Parameters\n----------")
    if name in ("plan", "estimate", "predict", "update_model", "load", "announce",
                "teammate_plan"):
        sections.append("Returns\n-------")
    for section in sections:
        assert section in doc, (name, section)


def test_class_properties_and_modules_are_documented():
    for cls in [GaussianProcess, Planner]:
        for section in ["Parameters\n----------", "Raises\n------", "Examples\n--------"]:
            assert section in inspect.getdoc(cls), (cls.__name__, section)
    for name in PROPERTIES:
        assert inspect.getdoc(getattr(GaussianProcess, name)), name
    for cls in [Planner, Plan, RootChild]:
        assert inspect.getdoc(cls), cls.__name__
        for name in PLANNER_CLASSES[cls.__name__][1]:
            assert inspect.getdoc(getattr(cls, name)), (cls.__name__, name)
    assert "row 0 in the south" in inspect.getdoc(Planner)
    for module in [pmcts, gp, pareto, planner, experiment]:
        assert inspect.getdoc(module), module.__name__
    assert "not bad input" in inspect.getdoc(pmcts.PmctsError)


@pytest.mark.parametrize(
    "obj", [GaussianProcess, Planner, *PUBLIC_FUNCTIONS], ids=lambda o: o.__name__
)
def test_docstring_examples_run(obj):
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    tests = finder.find(obj, obj.__name__, globs={})
    assert tests and tests[0].examples
    for test in tests:
        runner.run(test)
    assert runner.failures == 0


def stub_signatures(path):
    """``{name: [parameter names]}`` of the functions and methods in a ``.pyi`` file, plus the
    property names of each class."""
    tree = ast.parse(path.read_text())
    signatures, properties = {}, {}

    def parameters(node):
        return [a.arg for a in node.args.posonlyargs + node.args.args + node.args.kwonlyargs]

    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            signatures[node.name] = parameters(node)
        elif isinstance(node, ast.ClassDef):
            properties[node.name] = set()
            for item in node.body:
                if not isinstance(item, ast.FunctionDef):
                    continue
                decorators = {getattr(d, "id", None) for d in item.decorator_list}
                if "property" in decorators:
                    properties[node.name].add(item.name)
                else:
                    signatures[f"{node.name}.{item.name}"] = parameters(item)
    return signatures, properties


def runtime_parameters(obj):
    return list(inspect.signature(obj).parameters)


def test_stubs_match_runtime_signatures():
    signatures, _ = stub_signatures(PACKAGE_DIR / "pareto.pyi")
    assert set(signatures) == set(pareto.__all__)
    for name, params in signatures.items():
        assert runtime_parameters(getattr(pareto, name)) == params, name

    signatures, properties = stub_signatures(PACKAGE_DIR / "gp.pyi")
    assert properties["GaussianProcess"] == set(PROPERTIES)
    runtime_properties = {name for name, value in vars(GaussianProcess).items()
                          if inspect.isdatadescriptor(value) and not name.startswith("_")}
    assert runtime_properties == set(PROPERTIES)
    assert signatures["GaussianProcess.__new__"][1:] == runtime_parameters(GaussianProcess)
    for name in PUBLIC_METHODS:
        assert signatures[f"GaussianProcess.{name}"] == runtime_parameters(
            getattr(GaussianProcess, name)), name
    runtime_methods = {name for name, value in vars(GaussianProcess).items()
                       if callable(value) and not name.startswith("_")}
    assert runtime_methods == set(PUBLIC_METHODS)


def test_planner_stubs_match_runtime_signatures():
    signatures, properties = stub_signatures(PACKAGE_DIR / "planner.pyi")
    for name, (methods, class_properties) in PLANNER_CLASSES.items():
        cls = getattr(planner, name)
        assert properties[name] == set(class_properties), name
        runtime_properties = {attr for attr, value in vars(cls).items()
                              if inspect.isdatadescriptor(value) and not attr.startswith("_")}
        assert runtime_properties == set(class_properties), name
        runtime_methods = {attr for attr, value in vars(cls).items()
                           if callable(value) and not attr.startswith("_")}
        assert runtime_methods == set(methods), name
        stub_methods = {key.split(".", 1)[1] for key in signatures
                        if key.startswith(f"{name}.") and not key.split(".", 1)[1].startswith("_")}
        assert stub_methods == set(methods), name
        for method in methods:
            assert signatures[f"{name}.{method}"] == runtime_parameters(
                getattr(cls, method)), (name, method)
    assert signatures["Planner.__new__"][1:] == runtime_parameters(Planner)
    signatures, _ = stub_signatures(PACKAGE_DIR / "experiment.pyi")
    assert set(signatures) == set(experiment.__all__) == {"run_experiment"}
    assert signatures["run_experiment"] == runtime_parameters(experiment.run_experiment)


def stub_defaults(path, name):
    """The default values of function or method ``name`` (``Class.method``) in a stub."""
    tree = ast.parse(path.read_text())
    nodes = list(tree.body)
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            nodes += [item for item in node.body if node.name == name.split(".")[0]]
    function = next(node for node in nodes if isinstance(node, ast.FunctionDef)
                    and node.name == name.split(".")[-1])
    return [ast.literal_eval(d) for d in function.args.defaults]


@pytest.mark.parametrize(
    "stub, name, obj",
    [
        ("gp.pyi", "GaussianProcess.__new__", GaussianProcess),
        ("planner.pyi", "Planner.__new__", Planner),
        ("planner.pyi", "Planner.plan", Planner.plan),
        ("experiment.pyi", "run_experiment", experiment.run_experiment),
    ],
)
def test_stub_defaults_match_runtime(stub, name, obj):
    runtime = [p.default for p in inspect.signature(obj).parameters.values()
               if p.default is not inspect.Parameter.empty]
    assert stub_defaults(PACKAGE_DIR / stub, name) == runtime
