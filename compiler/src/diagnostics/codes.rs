//! The stable codes of every diagnostic `roarc` can emit.
//!
//! One table, so that a code is never reused for two meanings and the golden tests can
//! check that every code has at least one case (`Code::ALL`). Codes are grouped by the
//! phase that emits them: `E00xx` source and lexical, `E01xx` syntax, `E02xx` spec-set
//! structure, `E03xx` names, `E04xx` types, `E05xx` statements and constraints,
//! `W0xxx` warnings. A code, once published, keeps its meaning; retire it rather than
//! reuse it.

use super::Severity;

macro_rules! codes {
    ($($name:ident = $code:literal, $title:literal;)*) => {
        /// A diagnostic's stable code (`E0001`, `W0001`, ...).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $($name),* }

        impl Code {
            /// Every code, in table order.
            pub const ALL: &'static [Code] = &[$(Code::$name),*];

            /// The code as printed: `E0001`.
            pub fn as_str(self) -> &'static str {
                match self { $(Code::$name => $code),* }
            }

            /// A one-line description of what the code means, for the error index.
            pub fn title(self) -> &'static str {
                match self { $(Code::$name => $title),* }
            }
        }
    };
}

codes! {
    // Source and lexical structure (LANGUAGE.md §1, §2).
    InvalidUtf8 = "E0001", "the source is not valid UTF-8";
    NulByte = "E0002", "the source contains a NUL byte";
    UnexpectedCharacter = "E0003", "a character that starts no token";
    UnterminatedString = "E0004", "a string literal without its closing quote";
    InvalidEscape = "E0005", "an unknown escape sequence in a string";
    UnterminatedComment = "E0006", "a block comment without its closing `*/`";
    NumberOutOfRange = "E0007", "a numeric literal that does not fit its type";
    // Syntax (LANGUAGE.md §3 to §8).
    UnexpectedToken = "E0100", "a token the grammar does not expect here";
    UnexpectedEof = "E0101", "the file ends in the middle of a construct";
    ChainedComparison = "E0102", "comparisons do not chain";
    NestingTooDeep = "E0103", "an expression or block nested too deeply";
    UnknownField = "E0104", "a field that this kind of declaration does not have";
    DuplicateField = "E0105", "a field given twice in one declaration";
    MissingField = "E0106", "a required field is missing";
    // Spec-set structure (LANGUAGE.md §1).
    SecondAgent = "E0200", "a file declares more than one agent";
    AgentItemOutsideAgent = "E0201", "a task, recipe or action in a file without an agent";
    ImportNotFound = "E0202", "an imported file cannot be read";
    // Names (LANGUAGE.md §3 to §8).
    UnknownName = "E0300", "a name that is neither a variable, a local nor a constant";
    UnknownAgent = "E0301", "an agent that the spec set does not declare";
    UnknownType = "E0302", "a type that the spec set does not declare";
    UnknownFunction = "E0303", "a function, action or recipe that does not exist";
    UnknownError = "E0304", "an error that the agent does not declare";
    UnknownEnumValue = "E0305", "a value that the enum does not have";
    UnknownStructField = "E0306", "a field that the struct does not have";
    DuplicateDeclaration = "E0307", "a name declared twice";
    UnknownTask = "E0308", "a task that the agent does not declare";
    PrivateVariable = "E0309", "another agent's private variable";
    UnknownVariable = "E0310", "a variable that the agent does not declare";
    ReservedName = "E0311", "a name the language reserves";
    UnknownFailureKind = "E0312", "a failure kind the runtime does not have";
    // Types (LANGUAGE.md §3, §8).
    TypeMismatch = "E0400", "a value of another type than the one expected";
    WrongArity = "E0401", "a call with the wrong number of arguments";
    InvalidOperand = "E0402", "an operator applied to a type it does not accept";
    UntypedRuleVariable = "E0403", "a rule variable whose type cannot be inferred";
    OpaqueComparison = "E0404", "opaque values cannot be compared";
    RecursiveType = "E0405", "a type that contains itself";
    InvalidNewtypeBase = "E0406", "a newtype over a type that cannot be its base";
    NonConstantInit = "E0407", "a variable's initial value that is not a constant";
    EmptyEnum = "E0408", "an enum without values";
    StructLiteral = "E0409", "a struct literal that does not give each field of a struct once";
    WithinNotDouble = "E0410", "a `within` bound that is not a `double`";
    RetryCountNotInt = "E0411", "a `retry` count that is not an `int`";
    // Statements, constraints and recipes (LANGUAGE.md §5 to §8).
    SetForeignVariable = "E0500", "`set` on another agent's variable or on a local";
    ConstraintWithoutTarget = "E0501", "a constraint that names no agent variable";
    AbortNonIdentifier = "E0502", "`abort` of a value that is not an identifier";
    LetShadowing = "E0503", "a `let` that shadows a variable or a local";
    RecipeWithoutTask = "E0504", "a recipe that implements no task";
    ForeignAction = "E0505", "an action called from another agent";
    ActionInCondition = "E0506", "an action called inside a condition";
    FailureOutsidePre = "E0507", "`failure` used outside a recipe's `Pre`";
    PrimitiveInExpression = "E0508", "`make`, `ensure`, `wait`, `assert` used inside a condition";
    RecursiveRecipe = "E0509", "a recipe that calls itself, directly or not";
    SetReadOnly = "E0510", "`set` on a value that cannot be assigned";
    WithinNotAllowed = "E0511", "`within` on a statement that does not wait";
    EmptyParallel = "E0512", "a `parallel` block without branches";
    ParameterNotBound = "E0513", "a task parameter that its post never binds";
    ParameterShadowsVariable = "E0514", "a task parameter named like a variable of its agent";
    // Warnings (LANGUAGE.md §9).
    UnusedVariable = "W0001", "a variable or local that nothing reads";
    TaskWithoutRecipe = "W0002", "a task that no recipe implements";
    UnselectableRecipe = "W0003", "a recipe that can never be selected";
}

impl Code {
    /// Warnings are the `W` codes; everything else is an error.
    pub fn severity(self) -> Severity {
        if self.as_str().starts_with('W') {
            Severity::Warning
        } else {
            Severity::Error
        }
    }
}

impl std::fmt::Display for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
