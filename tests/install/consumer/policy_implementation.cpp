// The one file of the consumer that compiles the policy (policy.hpp: REMAPDP_SEPARATE_IMPLEMENTATION).
#include <remapdp/policy_implementation.hpp>
