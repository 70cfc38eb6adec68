# Makefile of the sksiam documentation (Sphinx).
#
#   make html     build into _build/html; every warning is an error
#   make clean    remove the build, the generated API pages and the gallery
#
# The Python that runs Sphinx: the active virtualenv's, else `python`.
# Override with e.g. `make html PYTHON=/path/to/venv/bin/python`.

PYTHON        ?= $(if $(VIRTUAL_ENV),$(VIRTUAL_ENV)/bin/python,python)
SPHINXOPTS    ?= -W --keep-going
SPHINXBUILD   ?= $(PYTHON) -m sphinx
SOURCEDIR     = .
BUILDDIR      = _build

.PHONY: help clean Makefile

help:
	@$(SPHINXBUILD) -M help "$(SOURCEDIR)" "$(BUILDDIR)" $(SPHINXOPTS) $(O)

clean:
	rm -rf "$(BUILDDIR)" generated auto_examples sg_execution_times.rst

# Every other target (html, linkcheck, ...) goes to sphinx-build -M.
%: Makefile
	@$(SPHINXBUILD) -M $@ "$(SOURCEDIR)" "$(BUILDDIR)" $(SPHINXOPTS) $(O)
