// camo - undefines the internal macros of macro_scope.hpp at the end of a header's body (no
// include guard on purpose).
// SPDX-License-Identifier: MIT
#undef CAMO_TRY
#undef CAMO_TRY_ASSIGN
#undef CAMO_DETAIL_TRY_ASSIGN
#undef CAMO_DETAIL_CHECK
#undef CAMO_DETAIL_ASSIGN
#undef CAMO_DETAIL_ASSIGN_
#undef CAMO_DETAIL_CAT
#undef CAMO_DETAIL_CAT2
#undef CAMO_RESTRICT
#undef CAMO_DETAIL_NN_VECTOR
