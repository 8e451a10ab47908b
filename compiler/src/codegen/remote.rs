//! Remote actions: the generated half of `roar_runtime::remote`.
//!
//! When agents run in several processes, only one owns the functional layer. Two pieces
//! make that transparent to every spec, whatever the transport:
//!
//! - `Forwarded<F>` implements every agent's action trait over an `ActionForwarder`:
//!   each method turns its arguments into values, forwards the call and reads the
//!   answer back as the typed result or the agent's error (`XError::from_name`);
//! - `dispatch` runs such a call on the real implementations in the owning process,
//!   checking agent, action, arity and argument types (a `BadCall`, never a panic).
//!
//! Methods are called by their trait's path (`ArmActions::reach(actions, ..)`) because
//! `dispatch` sees all the traits at once, and two agents may have actions of the same
//! name. No generated local is introduced next to the user's parameter names, so no
//! parameter can shadow one.

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::{CodegenError, Gen};
use crate::model::AgentId;

impl Gen<'_> {
    /// `AllActions`, `Forwarded` and its implementations, and `dispatch`.
    pub(super) fn remote(&self) -> Result<TokenStream, CodegenError> {
        let with_actions: Vec<AgentId> = (0..self.model.agents.len())
            .map(AgentId::from_index)
            .filter(|id| !self.model.agent(*id).actions.is_empty())
            .collect();
        let traits: Vec<_> = with_actions
            .iter()
            .map(|id| &self.names.agents[id.index()].actions_trait)
            .collect();
        let forwarded = with_actions
            .iter()
            .map(|id| self.forwarded_impl(*id))
            .collect::<Result<Vec<_>, _>>()?;
        let dispatch = self.dispatch(&with_actions);
        let all_actions = if traits.is_empty() {
            quote! {
                pub trait AllActions {}

                impl<A> AllActions for A {}
            }
        } else {
            quote! {
                pub trait AllActions: #(#traits)+* {}

                impl<A: #(#traits)+*> AllActions for A {}
            }
        };
        Ok(quote! {
            /// Every agent's actions: what `dispatch` runs calls on.
            #all_actions

            /// The agents' actions, run where the functional layer lives: each call goes
            /// through the forwarder (see `roar_runtime::remote`), and its answer comes
            /// back as the action's result or one of its agent's spec errors. A failure
            /// the spec cannot express (the transport's, a refused call, an answer of
            /// the wrong type or an undeclared error) ends the action with a panic that
            /// names the call; in a recipe the runtime contains it as the recipe's
            /// `Panic` failure, and the agent chooses again as for any failed recipe.
            #[derive(Clone, Debug)]
            pub struct Forwarded<F>(pub F);

            #(#forwarded)*
            #dispatch
        })
    }

    fn forwarded_impl(&self, id: AgentId) -> Result<TokenStream, CodegenError> {
        let agent = self.model.agent(id);
        let names = &self.names.agents[id.index()];
        let (tr, error) = (&names.actions_trait, &names.error);
        let mut methods = Vec::new();
        for (i, action) in agent.actions.iter().enumerate() {
            let method = &names.actions[i];
            let params = &names.action_params[i];
            let types = action
                .params
                .iter()
                .map(|p| self.rust_type(p.ty))
                .collect::<Result<Vec<_>, _>>()?;
            let ret = self.rust_type(action.ret)?;
            let (agent_name, action_name) = (&agent.name, &action.name);
            let args = if params.is_empty() {
                quote!(Vec::new())
            } else {
                quote!(vec![#(#params.to_value()),*])
            };
            methods.push(quote! {
                fn #method(&self, #(#params: #types),*)
                    -> impl ::std::future::Future<Output = Result<#ret, #error>> + Send {
                    rt::spec::forward(
                        self.0.clone(),
                        rt::remote::ActionCall::new(#agent_name, #action_name, #args),
                        #error::from_name,
                    )
                }
            });
        }
        Ok(quote! {
            impl<F: rt::remote::ActionForwarder> #tr for Forwarded<F> {
                #(#methods)*
            }
        })
    }

    fn dispatch(&self, with_actions: &[AgentId]) -> TokenStream {
        let mut arms = Vec::new();
        let mut agents = Vec::new();
        for id in with_actions {
            let agent = self.model.agent(*id);
            let names = &self.names.agents[id.index()];
            let tr = &names.actions_trait;
            agents.push(&agent.name);
            for (i, action) in agent.actions.iter().enumerate() {
                let method = &names.actions[i];
                let (agent_name, action_name) = (&agent.name, &action.name);
                let arity = Literal::usize_unsuffixed(action.params.len());
                let args = (0..action.params.len()).map(|k| {
                    let k = Literal::usize_unsuffixed(k);
                    quote!(rt::spec::remote_arg(&call, #k)?)
                });
                arms.push(quote! {
                    (#agent_name, #action_name) => {
                        rt::spec::remote_arity(&call, #arity)?;
                        rt::spec::remote_answer(#tr::#method(actions, #(#args),*).await)
                    }
                });
            }
        }
        // Without actions there is nothing to match (a lone `_` arm is a lint).
        let (actions, body) = if arms.is_empty() {
            (
                quote!(_actions),
                quote!(Err(rt::spec::no_such_action(&call, &[]))),
            )
        } else {
            (
                quote!(actions),
                quote! {
                    match (call.agent.as_str(), call.action.as_str()) {
                        #(#arms)*
                        _ => Err(rt::spec::no_such_action(&call, &[#(#agents),*])),
                    }
                },
            )
        };
        quote! {
            /// Runs a forwarded call on your implementations, in the process that owns
            /// the functional layer. An unknown agent or action, a wrong number of
            /// arguments or an argument of the wrong type is a `BadCall`; a spec error
            /// travels by its name.
            pub async fn dispatch<A: AllActions>(
                #actions: &A,
                call: rt::remote::ActionCall,
            ) -> Result<rt::Value, rt::remote::ActionFailure> {
                #body
            }
        }
    }
}
