# Copyright 2026 The resilient_mas_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Sphinx configuration of the documentation site (``scripts/build_docs.sh``).

Pages are MyST markdown; the API of ``resilient_mas_ros.core`` comes from its docstrings
(numpy style) and the command lines from their argparse parsers, so neither is restated.
"""
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's package, also where it is not installed

project = 'resilient_mas_ros'
author = 'The resilient_mas_ros authors'
copyright = '2026, The resilient_mas_ros authors'   # noqa: A001 - Sphinx's own name

extensions = ['myst_parser', 'sphinx.ext.autodoc', 'sphinx.ext.napoleon', 'sphinxarg.ext']
source_suffix = {'.md': 'markdown'}
root_doc = 'index'
exclude_patterns = ['_build', 'studies/**/*.md']
myst_heading_anchors = 4              # [text](page.md#a-heading) links resolve
myst_enable_extensions = ['dollarmath']
autodoc_member_order = 'bysource'
autodoc_default_options = {'members': True, 'undoc-members': False}
napoleon_numpy_docstring = True
napoleon_google_docstring = False
html_theme = 'alabaster'
html_static_path = []
napoleon_use_ivar = True              # dataclass fields: described once, not twice
# a numpy type such as "array (n,)" is cross-referenced by napoleon; 'n' names two attributes
suppress_warnings = ['ref.python']
