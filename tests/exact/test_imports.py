"""The exact checker is independent of the compiler: it imports only sos_sim.certificate."""


def test_exact_imports_only_the_certificate_package(imports):
    imports.check("sos_sim.exact", ("sos_sim.certificate", "sos_sim.exact"),
                  {"numpy", "scipy", "mpmath", "flint"})


def test_importing_the_exact_checker_loads_no_modelling_module(imports):
    assert imports.loaded_modules("import sos_sim.exact", (
        "sos_sim.poly", "sos_sim.sos", "sos_sim.similarity", "sos_sim.systems",
        "sos_sim.verify")) == []
